"""Optimal control of the swing on Crocoddyl's solvers, with the package's own dynamics.

:func:`swingleg_pin.optimal.dynamics.differential_model` is the leg (Pinocchio plus its
force layers) as a Crocoddyl differential action model over ``StateVector(2 nv)``; the
problems (least effort, tracking, swing frequency) and their solution stages are in
:mod:`swingleg_pin.optimal.problems` and :mod:`swingleg_pin.optimal.solve`; what defines a
swing, as plain data, in :mod:`swingleg_pin.optimal.setup` (importing this package loads
no Crocoddyl). See docs/optimal.md.
"""
