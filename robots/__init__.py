"""The robot descriptions, scenarios and thesis studies bundled with roboadapt (package data)."""
