"""The closed loop's state equation: a leg under a controller, its knee stop as an event.

:class:`ClosedLoop` is the right-hand side :func:`~swingleg_pin.simulation.simulate`
integrates (Pinocchio's ABA and the force layers, written in place where it
can); :func:`stop_event` is the knee stop's switching function along a run's
state, the event the integrator stops on.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np
import pinocchio as pin

from swingleg_pin.errors import SimulationError, SwingLegError
from swingleg_pin.forces import KneeStop
from swingleg_pin.leg import Leg
from swingleg_pin.reference.fourier import FourierSeries
from swingleg_pin.reference.gait import JointReference
from swingleg_pin.simulation.integrator import EventFunction, InPlaceRHS
from swingleg_pin.simulation.records import Controller


def stop_event(stop: KneeStop, reference: JointReference | None, nv: int) -> EventFunction:
    """The stop's switching function (:meth:`KneeStop.switching_function`) along a run's state.

    Vectorized over times (m,) and states (m, 2 nv); in error coordinates the
    knee's desired position and rate (:meth:`JointReference.coordinate`) are
    added back first. Carries ``g.scalar(t, y)`` for one state (root finding).
    """
    i, s, q0 = stop.index, stop.direction, stop.stop_position
    switching = stop.switching_function
    knee = reference.coordinate(i) if reference is not None else None
    # sampled as the root search evaluates it (a Fourier series summed directly): the
    # signs of the samples and of the bracket's re-evaluated ends agree to the last bit
    fourier = knee.series if knee is not None and isinstance(knee.series, FourierSeries) else None
    drift = float(np.asarray(knee.drift)[0]) if knee is not None else 0.0

    def knee_at(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        assert knee is not None
        if fourier is not None:
            qk, vk, _ = fourier.sample_all(t, polynomial=False)
            return qk[0] + drift * t, vk[0] + drift
        qk, vk, _ = knee.sample(t)
        return qk[:, 0], vk[:, 0]

    def g(t: np.ndarray, y: np.ndarray) -> np.ndarray:
        qi, vi = y[:, i], y[:, nv + i]
        if knee is not None:
            qk, vk = knee_at(t)
            qi, vi = qi + qk, vi + vk
        return np.asarray(switching(s * (qi - q0), s * vi))

    def scalar(t: float, y: np.ndarray) -> float:
        qi, vi = y.item(i), y.item(nv + i)
        if knee is not None:
            qk, vk, _ = knee.evaluate(t)
            qi, vi = qi + qk.item(0), vi + vk.item(0)
        return float(switching(s * (qi - q0), s * vi))

    event = cast(EventFunction, g)
    event.scalar = scalar
    return event


class ClosedLoop:
    """The state equation of a leg under a controller: ``y' = rhs(t, y)``.

    The state is ``y = (q, v)``, or with a reference the tracking error
    ``y = (q - q_d(t), v - v_d(t))`` (error coordinates: the integrator's error
    control then sees the error, not the motion). A sampled controller is called
    only by :meth:`sample_controller`, its torque held in between (zero-order
    hold); otherwise it is evaluated in every right-hand side.

    Attributes:
        rhs: the right-hand side (a closure over the leg's hot paths).
        samples: ``(time, torque)`` of every sample of a sampled controller.
        last_t, last_y: the latest evaluation (for error messages).
    """

    def __init__(
        self,
        plant: Leg,
        controller: Controller | None,
        reference: JointReference | None,
        sampled: bool,
    ) -> None:
        self.plant = plant
        self.controller = controller
        self.reference = reference
        self.sampled = sampled
        self.samples: list[tuple[float, np.ndarray]] = []
        self.last_t: float = 0.0
        self.last_y: np.ndarray | None = None
        self._zero = np.zeros(plant.nv)
        self._held = [self._zero]  # the torque a sampled controller holds
        self.rhs = self._make_rhs()

    def _make_rhs(self) -> Callable[[float, np.ndarray], np.ndarray]:
        plant, controller, reference = self.plant, self.controller, self.reference
        nv, zero, held, sampled = plant.nv, self._zero, self._held, self.sampled
        fd = plant.forward_dynamics
        if not plant.layers:  # no layer: straight to Pinocchio (a NaN makes the step fail)
            model, data = plant.model, plant.data

            def accel(q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
                return pin.aba(model, data, q, v, tau)
        else:
            accel = fd
        loop = self

        if reference is None and (sampled or controller is None):
            # a held torque (zero in a passive swing, a sampled controller's between its
            # samples): straight to Pinocchio, the layers added inline (a NaN state makes
            # the step fail and the run end with a SimulationError)
            model, data, aba = plant.model, plant.data, pin.aba
            layers = tuple(plant.layers)
            if not layers:

                def free(t: float, y: np.ndarray) -> np.ndarray:
                    loop.last_t, loop.last_y = t, y
                    return np.concatenate((y[nv:], aba(model, data, y[:nv], y[nv:], held[0])))

                def free_into(t: float, y: np.ndarray, out: np.ndarray) -> None:
                    loop.last_t, loop.last_y = t, y
                    out[:nv] = y[nv:]
                    out[nv:] = aba(model, data, y[:nv], y[nv:], held[0])

                free_rhs = cast(InPlaceRHS, free)
                free_rhs.into = free_into
                return free_rhs

            if len(layers) == 1 and isinstance(layers[0], KneeStop):
                # the knee stop alone, its scalar law inlined (KneeStop.add_torque)
                stop_layer = layers[0]
                i, sign, q_stop = stop_layer.index, stop_layer.direction, stop_layer.stop_position
                force = stop_layer._force

                def stopped_into(t: float, y: np.ndarray, out: np.ndarray) -> None:
                    loop.last_t, loop.last_y = t, y
                    tau = held[0].copy()
                    f = force(sign * (y.item(i) - q_stop), sign * y.item(nv + i))
                    if f != 0.0:
                        tau[i] -= sign * f
                    out[:nv] = y[nv:]
                    out[nv:] = aba(model, data, y[:nv], y[nv:], tau)

                def stopped(t: float, y: np.ndarray) -> np.ndarray:
                    out = np.empty(2 * nv)
                    stopped_into(t, y, out)
                    return out

                stopped_rhs = cast(InPlaceRHS, stopped)
                stopped_rhs.into = stopped_into
                return stopped_rhs

            def passive(t: float, y: np.ndarray) -> np.ndarray:
                loop.last_t, loop.last_y = t, y
                q, v = y[:nv], y[nv:]
                tau = held[0].copy()
                for layer in layers:
                    layer.add_torque(q, v, tau)
                return np.concatenate((v, aba(model, data, q, v, tau)))

            return passive

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            loop.last_t, loop.last_y = t, y
            if sampled and reference is not None:  # (without a reference: above)
                qd, vd, ad = reference.evaluate(t)
                a = accel(qd + y[:nv], vd + y[nv:], held[0])
                return np.concatenate((y[nv:], a - ad))
            if reference is not None:
                desired = reference.evaluate(t)
                q = desired[0] + y[:nv]
                v = desired[1] + y[nv:]
                tau = controller(t, q, v, desired) if controller is not None else zero
                return np.concatenate((y[nv:], fd(q, v, tau) - desired[2]))
            q, v = y[:nv], y[nv:]
            tau = controller(t, q, v) if controller is not None else zero
            return np.concatenate((v, fd(q, v, tau)))

        return rhs

    def to_state(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` of the integrated state ``y`` at time ``t``."""
        nv = self.plant.nv
        if self.reference is not None:
            qd, vd, _ = self.reference.evaluate(t)
            return qd + y[:nv], vd + y[nv:]
        return y[:nv], y[nv:]

    def from_state(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The integrated state ``y`` of ``(q, v)`` at time ``t``."""
        if self.reference is not None:
            qd, vd, _ = self.reference.evaluate(t)
            return np.concatenate((q - qd, v - vd))
        return np.concatenate((q, v))

    def sample_controller(self, t: float, y: np.ndarray) -> None:
        """Call the sampled controller at ``(t, y)`` and hold its torque (checked finite)."""
        q, v = self.to_state(t, y)
        name = self.plant.name
        try:
            tau = self.controller(t, q, v) if self.controller is not None else self._zero
        except (SwingLegError, FloatingPointError) as exc:  # (floating-point faults raise)
            raise SimulationError(
                f"{name}: controller failed at t = {t:.6g} s (q = "
                f"{np.array2string(q, precision=4)}, v = {np.array2string(v, precision=4)}): {exc}"
            ) from None
        if not np.isfinite(tau).all():
            raise SimulationError(
                f"{name}: controller torque is not finite at t = {t:.6g} s: {tau}"
            )
        self._held[0] = np.array(tau, dtype=float)
        self.samples.append((t, self._held[0]))


def floating_point_traps() -> np.errstate:
    """numpy's traps during a run: a fault raises ``FloatingPointError`` (reported as a
    divergence, or as a sampled controller's failure), never a warning."""
    return np.errstate(over="raise", divide="raise", invalid="raise")
