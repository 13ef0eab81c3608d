"""The live demo: a simulation per browser tab, in a worker process, drawn in a Viser scene."""
