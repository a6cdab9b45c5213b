"""Position-dependent models: Table I and Eqs. (47)-(48) (Case 2) of Cai & Song."""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..law import select
from ..params import Param
from .friction import Friction


def ripple(amplitude, frequency, phase, q):  # type: ignore[no-untyped-def]
    """``amplitude sin(frequency q + phase)``: the position ripple of Table I and of
    Eqs. (47)-(48) [N·m], elementwise (compiled with the laws that call it)."""
    return amplitude * np.sin(frequency * q + phase)


def check_amplitudes(model: Friction, pairs: tuple[tuple[str, str], ...], why: str) -> None:
    """Each ripple ``amplitude`` at most its ``mean`` (``pairs`` of parameter names), else
    a :class:`ParameterError` naming both, ending with ``why``."""
    for amp, mean in pairs:
        if np.any(model.values[amp] > model.values[mean]):
            raise ParameterError(
                f"friction '{model.name}': '{amp}' ({model.values[amp].tolist()}) must not "
                f"exceed '{mean}' ({model.values[mean].tolist()}){why}")


class PositionDependent(Friction):
    """Position-dependent model (Table I): ``tau_slip = a + b sin(c q + theta)``, a > b.

    The breakaway torque is ``tau_max`` if given, else the slip level at the same
    position (stiction equal to the local Coulomb level).
    """

    name = "position_dependent"
    params = (
        Param("a", doc="mean Coulomb torque [N·m]"),
        Param("b", doc="amplitude of the position ripple [N·m], < a"),
        Param("c", doc="spatial frequency of the ripple [1/rad]"),
        Param("theta", default=0.0, minimum=None, doc="phase of the ripple [rad]"),
        Param("tau_max", default=None,
              doc="breakaway torque [N·m]; defaults to a + b sin(c q + theta)"),
    )

    def validate(self) -> None:
        check_amplitudes(self, (("b", "a"),),
                         " (Table I requires a > b, so slip friction stays >= 0)")

    @staticmethod
    def law(q, v, a, b, c, theta, tau_max):  # type: ignore[no-untyped-def]
        slip = a + ripple(b, c, theta, q)
        return slip, select(np.isnan(tau_max), slip, tau_max)


class CaiSongCase2(Friction):
    """The friction of Case 2 (Section 5.2), Eqs. (47)-(48) with Table IV.

        tau_max  = tau_m0 + a0 sin(b0 q + theta0)                              (47)
        tau_slip = tau_b + tau_a (1 - exp(-|v| / qdot0)) + k_v |v|
                   + a sin(b q + theta)                                        (48)

    Eq. (48) is implemented as printed (friction rises from ``tau_b`` with speed).
    """

    name = "cai_song_case2"
    params = (
        Param("tau_m0", doc="mean breakaway torque [N·m]"),
        Param("a0", doc="breakaway ripple amplitude [N·m], <= tau_m0"),
        Param("b0", doc="breakaway ripple frequency [1/rad]"),
        Param("theta0", default=0.0, minimum=None, doc="breakaway ripple phase [rad]"),
        Param("tau_b", doc="slip torque at rest [N·m]"),
        Param("tau_a", doc="rise of slip torque with speed [N·m]"),
        Param("qdot0", minimum=0.0, strict=True, doc="velocity scale [rad/s], > 0"),
        Param("k_v", doc="viscous coefficient [N·m·s/rad]"),
        Param("a", doc="slip ripple amplitude [N·m], <= tau_b"),
        Param("b", doc="slip ripple frequency [1/rad]"),
        Param("theta", default=0.0, minimum=None, doc="slip ripple phase [rad]"),
    )

    def validate(self) -> None:
        check_amplitudes(self, (("a0", "tau_m0"), ("a", "tau_b")), ", or friction turns negative")

    @staticmethod
    def law(q, v, tau_m0, a0, b0, theta0, tau_b, tau_a, qdot0, k_v, a, b,  # type: ignore[no-untyped-def]
            theta):
        speed = np.abs(v)
        tau_max = tau_m0 + ripple(a0, b0, theta0, q)  # (47)
        slip = (tau_b + tau_a * (1.0 - np.exp(-speed / qdot0)) + k_v * speed
                + ripple(a, b, theta, q))  # (48)
        return slip, tau_max
