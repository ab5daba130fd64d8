"""Human-body (biodynamic) models of seated people and their fits to measured responses."""
