"""Zenoh key expressions, all under ``dic/<arm>/``. See docs/wire.md."""

from __future__ import annotations

from dataclasses import dataclass

DEFAULT_ARM = "arm"  # the arm id when none is given: keys dic/arm/...


@dataclass(frozen=True)
class Keys:
    """Every key of one arm. Public: plant/state, plant/ee, plant/wrench."""

    arm: str = DEFAULT_ARM

    @property
    def prefix(self) -> str:
        return f"dic/{self.arm}"

    # Public interface (fields fixed, outside tools rely on them).
    @property
    def plant_state(self) -> str:
        return f"{self.prefix}/plant/state"

    @property
    def plant_ee(self) -> str:
        return f"{self.prefix}/plant/ee"

    @property
    def plant_wrench(self) -> str:
        return f"{self.prefix}/plant/wrench"

    # Internal keys.
    @property
    def plant_step_limit(self) -> str:
        """An experiment's client -> a lockstep plant: the step it may integrate through."""
        return f"{self.prefix}/plant/step_limit"

    @property
    def plant_status(self) -> str:
        return f"{self.prefix}/plant/status"

    @property
    def config(self) -> str:
        return f"{self.prefix}/config"

    @property
    def plant_contact(self) -> str:
        """Plant -> anyone: the surfaces' wrench on the tip and the tip's penetration (arms with surfaces)."""
        return f"{self.prefix}/plant/contact"

    @property
    def wrench_estimate(self) -> str:
        """Orchestrator -> anyone: the external wrench estimated from the joints' torque sensors."""
        return f"{self.prefix}/orchestrator/wrench_estimate"

    def external_torque(self, joint: int | str) -> str:
        """Agent ``joint`` -> orchestrator: its angle and external torque, every estimate period."""
        return f"{self.prefix}/joint/{joint}/external_torque"

    @property
    def set_request(self) -> str:
        return f"{self.prefix}/orchestrator/set"

    def sense(self, joint: int) -> str:
        """Plant -> agent ``joint``: its own angle, velocity, measured torque."""
        return f"{self.prefix}/joint/{joint}/sense"

    def cmd(self, joint: int | str) -> str:
        """Agent ``joint`` -> plant: actuator command for one step."""
        return f"{self.prefix}/joint/{joint}/cmd"

    def drive(self, joint: int | str) -> str:
        """Agent ``joint`` -> its drive in the plant (``--pd-loop drive``): a drive command per decoupler period."""
        return f"{self.prefix}/joint/{joint}/drive"

    def angle(self, joint: int | str) -> str:
        """Agent ``joint`` -> its peers, at the decoupler rate."""
        return f"{self.prefix}/joint/{joint}/angle"

    def basis_angle(self, joint: int | str) -> str:
        """Agent ``joint`` -> orchestrator: the same angle at each basis step only (the schedule's posture)."""
        return f"{self.prefix}/joint/{joint}/basis_angle"

    def gains(self, joint: int) -> str:
        """Orchestrator -> agent ``joint``: its row of Z_theta (also a queryable)."""
        return f"{self.prefix}/joint/{joint}/gains"

    def stats(self, part: str) -> str:
        """Queryable of one process's counters (rejected messages and reasons)."""
        return f"{self.prefix}/stats/{part}"

    def final_stats(self, part: str) -> str:
        """A part's final statistics, published once as it stops."""
        return f"{self.prefix}/stats/{part}/final"

    def log(self, part: str) -> str:
        """A part's log lines (INFO and above), for recordings."""
        return f"{self.prefix}/log/{part}"

    def alive(self, part: str) -> str:
        """Liveliness token of one process, declared once its subscriptions are in place."""
        return f"{self.prefix}/alive/{part}"

    def link_of(self, key: str, receiver: str) -> tuple[str, int | None, int | None] | None:
        """The impairable link a received key belongs to: (link, src, dst), or None.

        Per-joint links (sense, cmd, gains) name the joint in ``src``; angle links
        name sending and receiving joints. Basis angles (received by the orchestrator)
        are not impaired (the orchestrator is scheduling, not control).
        """
        parts = key[len(self.prefix) + 1 :].split("/") if key.startswith(self.prefix + "/") else []
        if len(parts) == 3 and parts[0] == "joint" and parts[1].isdigit():
            joint, kind = int(parts[1]), parts[2]
            if kind in ("sense", "cmd", "gains"):
                return kind, joint, None
            if kind == "drive":  # a drive command travels the command link
                return "cmd", joint, None
            if kind == "angle" and receiver.startswith("agent") and receiver[5:].isdigit():
                return "angle", joint, int(receiver[5:])
            return None
        if parts == ["plant", "wrench"]:
            return "wrench", None, None
        if parts in (["plant", "state"], ["plant", "ee"]):
            return "state", None, None
        return None

    @property
    def stats_all(self) -> str:
        return f"{self.prefix}/stats/**"
