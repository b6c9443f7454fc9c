# The four-bar arm's designed exciting trajectory (thesis §4.4, beyond the thesis), output of
#   roboadapt excite robots/fourbar_arm.yaml --out robots/scenarios/trajectories/fourbar_excited.yaml \
#       --max-velocity 6,5 --max-acceleration 18,25 --period 6 --harmonics 4
# (within the §3.4.4 sinusoid's peak velocities and accelerations, the 9 N m torque limits on the
# nominal model and the joint limits).  Used by the chapter 4 drift study (runtime/studies_ch4.py).
# designed by roboadapt excite for fourbar_arm: objective min-eig, 4 harmonics, period 6 s, seed 0, best of 4 starts
# condition number of P over one period: 2.88866 (raw), 1.05273 (unit-diagonal column scaling)
# worst |value|/limit on a 960-point check grid: position 0.3770, velocity 0.9799, acceleration 0.9853, torque 0.3703
duration: 6.0
trajectory:
  type: fourier
  period: 6.0
  offset: [0.015474451756601839, -0.014541450019647422]
  sin:
  - [-2.894414863258875e-13, -1.3347304515021783e-14, 2.116832695609983e-15, 0.9235005757382616]
  - [1.2424780258386967e-08, 2.072323901723986e-09, 5.038084392715213e-09, 0.12498061280895731]
  cos:
  - [-8.050483096293221e-13, -1.5500744490291418e-14, -1.4117004735938818e-15, -0.41116894658224945]
  - [3.982372422708472e-09, 6.7074500069756435e-09, 6.964698672023648e-09, -1.163096268523986]
