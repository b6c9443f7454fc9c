"""roboadapt code generation (C emitter for the control and adaptation laws): not implemented yet (issue 3)."""
