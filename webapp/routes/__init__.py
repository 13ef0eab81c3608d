"""One router per resource: health, pages, runs, live."""
