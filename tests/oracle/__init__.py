"""Independent numerical test oracles for rigid-body dynamics.

* :mod:`tests.oracle.newton_euler` -- first-principles recursive Newton-Euler
  implementation in plain numpy (works with complex dtype for complex-step
  differentiation).
* :mod:`tests.oracle.pinocchio_model` -- the same robot spec built as a
  Pinocchio model, with thin wrappers around Pinocchio's algorithms.

Both take the neutral robot ``spec`` dict described in
:mod:`tests.oracle.newton_euler`.
"""
