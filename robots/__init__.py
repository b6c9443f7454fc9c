"""The bundled robot descriptions and scenarios (package data; ``roboadapt examples`` lists them)."""
