"""The one session a part takes a role's messages from: its plant's sensing, its orchestrator's gain rows.

A part locks onto the session of the first valid message of the role it hears (``Message.source``, the
sender's Zenoh session id) and refuses, with a reason, every later one from another session: a second
plant or orchestrator on the same arm (started by mistake past its own start check, or by a program that
skips it) is then refused and counted, not applied. When the role's liveliness token vanishes (the part died,
or its link to the router), the lock is released, so that the one started again in its place is followed.

A sender that names no session (``source`` None: not one of this project's buses) is refused once a lock is
held, and taken without locking before. This tells sessions apart; it does not prove who sent: any sender may
name any id, and only the secure profile's access rules keep the key itself to its role.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SenderLock:
    """Which session ``role``'s messages are taken from, and how many from others were refused.

    Attributes:
        role: "plant" or "orchestrator", as the reasons name it.
        source: The session followed (None: none yet, or released).
        refused: Messages refused for coming from another session (or from one that names none).
        others: The other sessions seen, in order (the part logs each once).
    """

    role: str
    source: str | None = None
    refused: int = 0
    others: tuple[str, ...] = ()

    def check(self, source: str | None) -> str | None:
        """Take a valid message from ``source``: None if it may be applied (locking onto ``source`` when no
        session is followed yet), else why not (and it is counted)."""
        if self.source is None:
            if source is not None:
                self.source = source
            return None
        if source == self.source:
            return None
        self.refused += 1
        if source is not None and source not in self.others:
            self.others = (*self.others, source)
        who = "a sender that names no session" if source is None else f"session {source}"
        return f"from a second {self.role} ({who}; this part follows the {self.role} of session {self.source})"

    def release(self) -> None:
        """The role's token vanished: follow the next session that sends."""
        self.source = None
