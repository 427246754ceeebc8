"""`dic set`'s request: what it refuses before it reaches the arm, and how a path of poses is paced."""

from types import SimpleNamespace

import pytest

from dicontrol.common.errors import DicError
from dicontrol.launch.set_request import SetRequest, apply_set


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({}, "needs at least one of"),
        ({"poses": ((0.1, 0.2, 0.3),), "q0": (0.0, 0.0)}, "give --pose or --q0, not both"),
        ({"poses": ((0.1, 0.2),)}, "takes 3 numbers"),
        ({"poses": ((0.1, 0.2, 0.3), (0.1, 0.2, 0.4)), "every_s": 0.0}, "--every must be positive"),
    ],
)
def test_a_request_that_cannot_be_made_is_refused_with_the_reason(kwargs, message):
    """Nothing to change, a pose and a posture at once, a pose of 2 numbers, a path without a pace: refused."""
    with pytest.raises(DicError, match=message):
        SetRequest(**kwargs)


class _Arm:
    """A client that records the set requests and the simulated times waited for."""

    def __init__(self):
        self.t, self.sets, self.waits = 1.5, [], []

    def set(self, **request):
        self.sets.append(request)
        return {"ok": True, "effective_k": len(self.sets)}

    def wait_sim_time(self, t, timeout_s):
        self.waits.append(t)
        self.t = t

    def wait_pair(self, k, timeout_s):
        return (SimpleNamespace(t=self.t),)


def test_a_path_sends_the_changes_with_its_first_pose_and_each_next_pose_every_interval():
    """The stiffness goes with the first pose only; each later pose waits until the simulation has run --every
    more seconds; every reply reaches the caller with its pose."""
    arm, replies = _Arm(), []
    poses = ((0.1, 0.2, 0.3), (0.1, 0.2, 0.4), (0.1, 0.3, 0.4))
    apply_set(arm, SetRequest(stiffness=(400.0, 400.0), poses=poses, every_s=2.0), lambda r, p: replies.append(p))
    assert arm.sets == [
        {"stiffness": [400.0, 400.0], "pose": [0.1, 0.2, 0.3]},
        {"pose": [0.1, 0.2, 0.4]},
        {"pose": [0.1, 0.3, 0.4]},
    ]
    assert arm.waits == [3.5, 5.5] and replies == [list(p) for p in poses]
    arm, replies = _Arm(), []
    apply_set(arm, SetRequest(decoupler=False), lambda r, p: replies.append((r["effective_k"], p)))
    assert arm.sets == [{"decoupler": False}] and replies == [(1, None)]
