"""Control: scripted control-point scenarios now; phase programs and operations later."""
