"""One APIRouter per resource: health, pages (/ and /live), replay (/replay), runs, sessions,
fits, and the live scene's websocket (carried to its viser server on loopback)."""
