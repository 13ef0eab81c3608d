"""paperviz: dynamic paper bending without creases, simulated, seen and replayed."""

__version__ = "0.1.0"
