"""Many runs stepped together: the batched simulator.

:func:`simulate_batch` integrates N runs (:class:`BatchMember`) in lockstep:
each pass of its loop tries one Dormand-Prince 5(4) step of every unfinished
member, and every stage of those steps is one batched right-hand side:
``rneaInParallel`` for the computed-torque controllers, the force layers
vectorized (:meth:`~swingleg_pin.forces.ForceLayer.batch`), the references
vectorized (:class:`~swingleg_pin.reference.batch.ReferenceBatch`), and
``abaInParallel`` for the plants (one ``ModelPool`` per distinct model).

What each member keeps for itself: its step size and error control (its own
rtol, atol, max step), its stop events (engagement and no-adhesion release,
located on its own interpolant and landed on by redoing its step, exactly as
:func:`~swingleg_pin.simulation.simulate` does), its control instants, output
grid, work budget and failure. A member that finishes or fails leaves the
active set; the others go on. The per-member bookkeeping is array arithmetic;
only members with an event in the step, a control instant (a sampled
controller is called member by member: the consensus controller's gains need
``computeABADerivatives``, which has no batched version) or a failure are
handled one by one in Python.

Every operation is either elementwise over members or a per-member call, so a
member's result does not depend on the batch's size or order (bit for bit);
it equals the scalar :func:`~swingleg_pin.simulation.simulate` of that member
to the integrator's rounding (the same algorithm; the batched Pinocchio calls
and the vectorized layers and references round differently in the last bits).
"""

from swingleg_pin.simulation.batch.lockstep import simulate_batch, simulate_by_structure
from swingleg_pin.simulation.batch.members import BatchMember, BatchResult

__all__ = ["BatchMember", "BatchResult", "simulate_batch", "simulate_by_structure"]
