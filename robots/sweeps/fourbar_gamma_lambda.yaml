# §3.4.5 extended: the adaptation gain γ against λ on the §3.4.4 sinusoids (k_d = 3), 20 × 20.
name: fourbar_gamma_lambda
base: ../scenarios/thesis/s3_4_4_adaptive.yaml
axes:
  - {path: gains.Gamma, logspace: [0.003, 1.0, 20]}
  - {path: gains.Lambda, linspace: [2, 40, 20]}
metrics: [peak_error_deg, rms_error_deg, final_error_deg, final_param_error_norm]
