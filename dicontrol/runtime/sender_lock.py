"""The one session a part takes a role's messages from: its plant's sensing, its orchestrator's gain rows.

A part locks onto the session of the first valid message of the role it hears (``Message.source``, the
sender's Zenoh session id) and refuses, with a reason, every later one from another session: a second
plant or orchestrator on the same arm (started by mistake past its own start check, or by a program that
skips it) is then refused and counted, not applied.

Three ways back to a part started in the followed one's place:

- its liveliness token vanishing releases the lock; until the token is there again, a late message of the
  session that left (one queued before the vanishing was heard, or held by an impairment) is refused, not
  followed;
- the token appearing again ends that refusal, so a session that reconnects (a router restart) is followed
  again;
- ``switch_after`` valid messages in a row from one other session, with none from the followed one between
  them, make the part follow that session (and say so): the followed part is gone even where its token did not
  vanish (two plants share one token key, whose vanishing is heard only when both are gone), or where a late
  message of the old session was followed after all. A second part sending beside a live first one never gets
  that many in a row.

A sender that names no session (``source`` None: not one of this project's buses) is refused once a lock is
held, and taken without locking before. This tells sessions apart; it does not prove who sent: any sender may
name any id, and only the secure profile's access rules keep the key itself to its role.
"""

from __future__ import annotations

from dataclasses import dataclass

SWITCH_AFTER_S = 0.5  # how long another session's messages alone must come before it is followed [s]


@dataclass
class SenderLock:
    """Which session ``role``'s messages are taken from, and how many from others were refused.

    Attributes:
        role: "plant" or "orchestrator", as the reasons name it.
        switch_after: Valid messages in a row from one other session that make it the one followed.
        source: The session followed (None: none yet, or released).
        gone: The session followed before the role's token vanished, refused until the token is back.
        refused: Messages refused for coming from another session (or from one that names none).
        others: The other sessions seen, in order (the part logs each once).
        switches: Times the lock moved to another session after ``switch_after`` messages in a row.
    """

    role: str
    switch_after: int
    source: str | None = None
    gone: str | None = None
    refused: int = 0
    others: tuple[str, ...] = ()
    switches: int = 0
    _run_source: str | None = None
    _run: int = 0

    def check(self, source: str | None) -> str | None:
        """Take a valid message from ``source``: None if it may be applied (locking onto ``source`` when no
        session is followed yet, or switching to it, see the module's docstring), else why not (and it is
        counted)."""
        if self.source is None:
            if source is not None and source == self.gone:
                return self._refuse(source, f"from the {self.role} that left (session {source})")
            if source is not None:
                self.source, self._run = source, 0
            return None
        if source == self.source:
            self._run = 0
            return None
        if source is not None:
            self._run = self._run + 1 if source == self._run_source else 1
            self._run_source = source
            if self._run >= self.switch_after:
                self.source, self._run = source, 0
                self.switches += 1
                return None
        who = "a sender that names no session" if source is None else f"session {source}"
        return self._refuse(
            source, f"from a second {self.role} ({who}; this part follows the {self.role} of session {self.source})"
        )

    def _refuse(self, source: str | None, why: str) -> str:
        self.refused += 1
        if source is not None and source not in self.others:
            self.others = (*self.others, source)
        return why

    def vanished(self) -> None:
        """The role's token vanished: follow the next session that sends, but not the one that left."""
        if self.source is not None:
            self.gone = self.source
        self.source, self._run = None, 0

    def appeared(self) -> None:
        """The role's token appeared: the session that left may be back (it reconnected), so it may be followed."""
        self.gone = None
