# §3.4.7C / §5.3: parameter drift on a non-exciting trajectory (a constant set-point) with
# velocity-sensor noise, with and without the dead zone on s, over 600 simulated seconds,
# five noise seeds each.
name: fourbar_noise_deadzone
base: ../scenarios/fourbar_slotine_li.yaml
set:
  duration: 600
  trajectory: {type: expression, q: ["pi/4", "pi/6"]}
  sensors: {velocity_noise: 0.05}
axes:
  - {path: gains.deadzone, values: [0, 0.02]}
  - {path: seed, values: [0, 1, 2, 3, 4]}
metrics: [peak_error_deg, rms_error_deg, final_error_deg, final_param_error_norm]
