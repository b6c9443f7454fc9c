"""roboadapt symbolic core: YAML description -> exact Lagrangian dynamics, parameters, regressors, checks."""
