"""The paperviz web app: a FastAPI server with the live Viser demo, the headless API and,
on the same port, the scene's websocket. `webapp.main.create_app(settings)` assembles it."""
