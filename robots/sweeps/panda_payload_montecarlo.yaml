# The Panda's unknown payload, Monte-Carlo: total mass uniform in 0.05–5 kg, centre of mass
# offset at random (±3 cm sideways, 0–10 cm along the tool axis from the load frame), a
# box-like inertia that scales with the mass. Slotine–Li adaptive against computed torque with
# the nominal guess (1.5 kg, the description's), 1000 draws each.
name: panda_payload_montecarlo
base: ../scenarios/panda_payload_adaptive.yaml
axes:
  - name: controller
    values:
      - {law: slotine-li, adaptation: gradient}
      - {law: computed-torque, adaptation: none, gains.omega: 10}
  - {name: mass, path: plant.parameters.m_load, uniform: [0.05, 5.0]}
  - {name: cx, uniform: [-0.03, 0.03]}
  - {name: cy, uniform: [-0.03, 0.03]}
  - {name: cz, uniform: [0.0, 0.1]}
samples: 1000
seed: 0
derive:
  # first moments m·c and the inertia about the load frame's origin, I_o = I_c + m(cᵀc E − c cᵀ),
  # with I_c = m·diag(0.0027, 0.0027, 0.0013) (the nominal load's 0.004/0.004/0.002 at 1.5 kg)
  plant.parameters.mx_load: mass*cx
  plant.parameters.my_load: mass*cy
  plant.parameters.mz_load: mass*cz
  plant.parameters.Ixx_load: mass*(0.0027 + cy^2 + cz^2)
  plant.parameters.Iyy_load: mass*(0.0027 + cx^2 + cz^2)
  plant.parameters.Izz_load: mass*(0.0013 + cx^2 + cy^2)
  plant.parameters.Ixy_load: -mass*cx*cy
  plant.parameters.Ixz_load: -mass*cx*cz
  plant.parameters.Iyz_load: -mass*cy*cz
metrics: [peak_error_deg, rms_error_deg, final_error_deg, final_param_error_norm]
