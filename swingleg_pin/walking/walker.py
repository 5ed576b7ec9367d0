"""The :class:`Walker` protocol: what every walker provides, and the step map built on it.

A walker's state ``x`` (2 nv,) is its stance model's ``(q, v)`` just after heel strike;
the Poincare section's coordinates are ``z = (theta1, theta1', theta2')`` for every walker
(:data:`SECTION_NAMES`), embedded as ``x = E z`` (the walker's ``embedding``) and read back
as ``z = S x`` (``selection``). :meth:`Walker.step` takes one step, from a heel strike to
the next, and with ``variational`` returns ``dx+/dx0`` of the whole step (phases,
saltation matrices and impacts chained, all exact). :func:`step_map` is then one
function for every walker: ``dz+/dz = S (dx+/dx0) E``.

A new walker is one new module with a class that has these members, and one line in
:mod:`swingleg_pin.walking.walkers`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np

Outcome = Literal[
    "step",
    "fell_backward",
    "hip_below_ground",
    "no_heel_strike",
    "impact_needs_pull",
    "heel_strike_before_knee_lock",
    "stance_knee_buckled",
]

#: The section's coordinates, the same for every walker.
SECTION_NAMES = ("theta1_rad", "theta1_dot_rad_s", "theta2_dot_rad_s")


@dataclass(frozen=True)
class Impact:
    """A heel strike: the new stance state and what the impulse did.

    Attributes:
        x_plus: the new stance model's state, (2 nv,).
        impulse: the impulse on the new stance foot (N s, slope frame x and z), (2,).
        trailing_normal_velocity: the trailing foot's velocity along the slope normal
            after the impulse (m/s; < 0 would need the ground to pull).
        kinetic_energy_lost: kinetic energy removed by the impulse (J).
        jacobian: ``dx+/dx-`` (2 nv, 2 nv) of the impact map, or None.
        work: energy put in just before the impulse (J; a push-off's), 0 when passive.
        reset_loss: energy the model's reset removes besides the impulse (J; the knee-stop
            walker's straightening of its new stance leg), 0 for the other walkers.
    """

    x_plus: np.ndarray
    impulse: np.ndarray
    trailing_normal_velocity: float
    kinetic_energy_lost: float
    jacobian: np.ndarray | None = None
    work: float = 0.0
    reset_loss: float = 0.0


@dataclass
class StepResult:
    """One step from a state just after heel strike.

    Attributes:
        outcome: ``"step"`` or how it fell.
        time: the step's duration, or the time of the fall (s).
        x_minus: the state at the event; impact: the heel strike (None for a fall).
        monodromy: ``Phi`` of the last phase at its event, when variational.
        transition: ``dx+/dx0`` (2 nv, 2 nv) of the whole step, when variational;
        time_gradient: ``dT/dx0`` (2 nv,) of the step's duration, when variational.
        t, x: the dense samples of the stance phases (for figures), (m,), (m, 2 nv).
        knee_strike_time: when the swing knee locked (s; walkers with a knee lock);
        knee_strike_state: the state just before the lock, (2 nv,).
        energy_lost: kinetic energy lost by event (J): ``{"knee": ..., "heel": ...}``.
        work: energy put in by the walker's actuation (J) by source, ``{"push_off": ...,
            "actuators": ...}`` (positive work); empty for a passive walker.
        integrals: every quantity the walker integrates over the stance phase, by name
            (its powers' work in J, an actuated walker's squared torques in N^2 m^2 s).
    """

    outcome: Outcome
    time: float
    x_minus: np.ndarray
    impact: Impact | None = None
    monodromy: np.ndarray | None = None
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    transition: np.ndarray | None = None
    time_gradient: np.ndarray | None = None
    knee_strike_time: float | None = None
    knee_strike_state: np.ndarray | None = None
    energy_lost: dict[str, float] = field(default_factory=dict)
    work: dict[str, float] = field(default_factory=dict)
    integrals: dict[str, float] = field(default_factory=dict)


@dataclass
class BatchSteps:
    """One step of many walkers (:meth:`Walker.step_batch`).

    Attributes:
        outcome: each member's outcome (as :attr:`StepResult.outcome`), (m,).
        time: the step's duration or the time of the fall (s), (m,).
        x_plus: the state after the heel strike (m, 2 nv); NaN rows for falls.
    """

    outcome: list[str]
    time: np.ndarray
    x_plus: np.ndarray


@dataclass(frozen=True)
class MapValue:
    """The step map at ``z``: ``z+``, its Jacobian (3, 3) or None, the step and the outcome."""

    z_plus: np.ndarray | None
    jacobian: np.ndarray | None
    step: StepResult


class Walker(Protocol):
    """What every walker provides (see the module docstring).

    Attributes:
        parameters: its parameters (a dataclass with ``kind``, ``leg_length``, ``gravity``,
            ``total_mass`` (kg), ``powered`` (whether it puts energy in) and ``as_dict()``).
        slope: the slope (rad, > 0 downhill).
        embedding: ``E`` (2 nv, 3); selection: ``S`` (3, 2 nv).
        state_names: the names of ``x``'s entries, with units.
    """

    @property
    def parameters(self) -> Any: ...

    @property
    def slope(self) -> float: ...

    @property
    def embedding(self) -> np.ndarray: ...

    @property
    def selection(self) -> np.ndarray: ...

    @property
    def state_names(self) -> tuple[str, ...]: ...

    def step(
        self, x0: np.ndarray, max_time: float = 10.0, variational: bool = False,
        dense: bool = False,
    ) -> StepResult:  # fmt: skip
        """One step from ``x0`` (just after heel strike) to the next heel strike or a fall."""
        ...

    def step_batch(self, X0: np.ndarray, max_time: float = 10.0, threads: int = 1,
                   rtol: float = 1e-9, atol: float = 1e-11) -> BatchSteps:  # fmt: skip
        """One step of each row of ``X0`` (m, 2 nv), in lockstep
        (:mod:`swingleg_pin.walking.batch`)."""
        ...

    def on_slope(self, slope: float) -> Walker:
        """The same walker on another slope (rad)."""
        ...

    def starting_guesses(self) -> list[np.ndarray]:
        """Section states to start Newton from."""
        ...

    def segment_lengths(self) -> tuple[float, float]:
        """Thigh and shank lengths (m) for drawing (a straight leg: half and half)."""
        ...

    def energy(self, x: np.ndarray) -> float:
        """Kinetic plus potential energy of the stance model at ``x`` (J)."""
        ...

    def coarse(self) -> Walker:
        """A cheaper copy for Newton's first iterations (looser integration; itself when its
        steps are cheap): the gait found on it is polished on this walker."""
        ...

    def report(self, z: np.ndarray) -> dict[str, Any]:
        """The walker's own sections of a walk summary at the gait ``z`` (an actuated
        walker's torques; empty for a passive one)."""
        ...


def section_state(walker: Walker, z: np.ndarray) -> np.ndarray:
    """The full state ``x = E z`` just after heel strike."""
    return walker.embedding @ np.asarray(z, dtype=float)


def step_map(walker: Walker, z: np.ndarray, jacobian: bool = False,
             max_time: float = 10.0) -> MapValue:  # fmt: skip
    """The step map on the section: ``z+`` (None after a fall) and, with ``jacobian``,
    ``dz+/dz = S (dx+/dx0) E`` (exact: variational equations, saltation, impact)."""
    result = walker.step(section_state(walker, z), max_time, variational=jacobian)
    if result.outcome != "step" or result.impact is None:
        return MapValue(None, None, result)
    z_plus = walker.selection @ result.impact.x_plus
    if not jacobian:
        return MapValue(z_plus, None, result)
    assert result.transition is not None
    return MapValue(z_plus, walker.selection @ result.transition @ walker.embedding, result)
