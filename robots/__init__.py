"""The robot descriptions, scenarios, sweeps and thesis studies bundled with roboadapt (package data,
``bundled:NAME`` on the command line)."""
