"""roboadapt runtime: the command line (and, next, compiling and simulating the generated C)."""
