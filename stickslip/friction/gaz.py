"""The smooth sigmoid friction identified for the Franka Emika Panda by Gaz et al.

C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic
Identification of the Franka Emika Panda Robot With Retrieval of Feasible Parameters
Using Penalty-Based Optimization", IEEE RA-L 4(4), 2019. Their model adds

    tau_f(v) = phi1 / (1 + exp(-phi2 (v + phi3))) - phi1 / (1 + exp(-phi2 phi3))

to the inverse dynamics, so the friction torque acting on the joint is ``-tau_f(v)``.
It is smooth, vanishes at ``v = 0`` (no stiction) and is slightly asymmetric
(``phi3`` shifts the sigmoid).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..exceptions import ParameterError
from ..params import Param
from .friction import Friction

# Per-joint values for panda_joint1 ... panda_joint7, as published with the paper
# (supplementary material and the authors' public model, FrankaEmikaPandaDynModel).
GAZ_PANDA = {
    "phi1": (0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489),
    "phi2": (5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336),
    "phi3": (0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526),
}
PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))


class GazSigmoid(Friction):
    """Gaz et al. (2019) sigmoid friction; without parameters, the published Panda preset.

    With no ``phi1, phi2, phi3`` given, joints named ``panda_joint1`` ... ``panda_joint7``
    get the published values and any other joint (the fingers) gets none.
    """

    name = "gaz_panda"
    smooth = True
    symmetric = False
    params = (
        Param("phi1", default=None, doc="sigmoid amplitude [N·m]"),
        Param("phi2", default=None, doc="sigmoid slope [s/rad]"),
        Param("phi3", default=None, minimum=None, doc="sigmoid offset [rad/s]"),
    )

    def validate(self) -> None:
        given = [k for k in ("phi1", "phi2", "phi3") if self.values[k] is not None]
        if given and len(given) != 3:
            raise ParameterError(
                f"friction '{self.name}': give all of phi1, phi2, phi3 or none (the Panda "
                f"preset); got only {', '.join(given)}"
            )
        self.preset = not given

    def bind(self, nv: int, joint_names: Sequence[str]) -> None:
        if self.preset:
            missing = [j for j in PANDA_JOINTS if j not in joint_names]
            if missing:
                raise ParameterError(
                    f"friction '{self.name}': the Panda preset needs joints "
                    f"{', '.join(PANDA_JOINTS)}; this robot has {', '.join(joint_names)}. "
                    "Give phi1, phi2, phi3 for its joints."
                )
            arrays = {k: np.zeros(nv) for k in GAZ_PANDA}
            for k, values in GAZ_PANDA.items():
                for joint, value in zip(PANDA_JOINTS, values, strict=True):
                    arrays[k][list(joint_names).index(joint)] = value
            arrays["phi2"][arrays["phi1"] == 0.0] = 1.0
            for k, arr in arrays.items():
                arr.setflags(write=False)
                setattr(self.p, k, arr)
                self.values[k] = arr
        super().bind(nv, joint_names)

    @staticmethod
    def law(q, v, phi1, phi2, phi3):  # type: ignore[no-untyped-def]
        # tau_f = phi1 (s(phi2 (v + phi3)) - s(phi2 phi3)), s the logistic function written
        # 1/(1 + exp(-x)) = (1 + tanh(x/2))/2 so that large |x| cannot overflow. tau_f has
        # the sign of v (s increases), so -sgn(v) |tau_f| is the torque -tau_f.
        torque = phi1 * (0.5 * (1.0 + np.tanh(0.5 * (phi2 * (v + phi3))))
                         - 0.5 * (1.0 + np.tanh(0.5 * (phi2 * phi3))))
        return np.abs(torque), 0.0
