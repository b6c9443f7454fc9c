"""roboadapt code generation: the C emitter for the control and adaptation laws, the plant, the closed loop and the deployment kit."""
