"""A serial chain read from its Pinocchio model into arrays for the kernels.

Joint placements, joint axes from each joint's motion subspace and tip-frame
placements come from the model, so no kernel knows anything about a robot.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from multipreview.errors import MultipreviewError
from multipreview.robot import Robot


class ModelArrays(NamedTuple):
    """A serial chain as arrays, read from a Pinocchio model.

    Attributes:
        R_par: ``(n, 3, 3)`` rotation of each joint's placement in its parent.
        p_par: ``(n, 3)`` translation of each joint's placement [m].
        axis: ``(n, 3)`` joint axis in the joint frame.
        prismatic: ``(n,)`` True for a prismatic joint.
        tip_local: ``(n, 3)`` each link tip in its joint's frame [m] (the hand last).
        hand_rotation: ``(3, 3)`` hand frame orientation in the last joint's frame.
    """

    R_par: NDArray[np.float64]
    p_par: NDArray[np.float64]
    axis: NDArray[np.float64]
    prismatic: NDArray[np.bool_]
    tip_local: NDArray[np.float64]
    hand_rotation: NDArray[np.float64]


def model_arrays(robot: Robot) -> ModelArrays:
    """Read the chain of ``robot`` into arrays for the kernels.

    Raises:
        MultipreviewError: a tip frame does not move with its link's joint.
    """
    model = robot.model
    n = robot.nq
    R_par = np.empty((n, 3, 3))
    p_par = np.empty((n, 3))
    axis = np.empty((n, 3))
    prismatic = np.zeros(n, dtype=np.bool_)
    q0 = np.zeros(model.nq)
    for j in range(1, n + 1):
        R_par[j - 1] = model.jointPlacements[j].rotation
        p_par[j - 1] = model.jointPlacements[j].translation
        jm = model.joints[j]
        jd = jm.createData()
        jm.calc(jd, q0)
        S = np.asarray(jd.S).reshape(6)
        prismatic[j - 1] = bool(np.linalg.norm(S[3:]) == 0.0)
        axis[j - 1] = S[:3] if prismatic[j - 1] else S[3:]
    tip_local = np.empty((n, 3))
    for i, fid in enumerate(robot.tip_frame_ids):
        frame = model.frames[fid]
        if int(frame.parentJoint) != i + 1:
            raise MultipreviewError(
                f"tip frame {frame.name!r} of link {i + 1} moves with joint "
                f"{model.names[frame.parentJoint]!r}, not {model.names[i + 1]!r}"
            )
        tip_local[i] = frame.placement.translation
    hand = model.frames[robot.tip_frame_ids[-1]].placement.rotation.copy()
    return ModelArrays(R_par, p_par, axis, prismatic, tip_local, hand)
