"""Link impairments as values: what a spec says, how it parses, and the fate it draws for each message.

A spec names a link, optionally a selector, and fields::

    angle:delay=20ms,jitter=5ms        every agent-to-agent angle link
    angle:2->0:loss=5%                 joint 2's angles as agent 0 receives them
    cmd:1:delay=2ms                    joint 1's commands to the plant
    sense:*:loss=1%,burst=5            every joint's sensing, bursty loss

Fields: ``delay`` and ``jitter`` (a duration with its unit: us, ms or s),
``dist`` (uniform or normal), ``loss`` (a percentage or a fraction), ``burst``
(mean burst length in messages, >= 1: Gilbert-Elliott loss), ``dup`` (share of
messages delivered twice), ``reorder`` (yes/no: may a message overtake an
earlier one). Jitter is a bound: uniform draws in [-jitter, +jitter], normal
draws N(0, (jitter/3)^2) clipped to the same bound; a delay never goes below 0.
Rules apply in order, each overriding the fields it sets on the links it selects.
"""

from __future__ import annotations

import json
import math
import random
import re
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from dicontrol.common.bounded_yaml import load_yaml
from dicontrol.common.errors import ConfigError, quoted

LINKS = ("sense", "cmd", "angle", "gains", "wrench", "state")
PER_JOINT = ("sense", "cmd", "gains")  # selector: the joint index
PAIRED = ("angle",)  # selector: SRC->DST
FIELDS = ("delay", "jitter", "dist", "loss", "burst", "dup", "reorder")
DISTS = ("uniform", "normal")


class ImpairmentError(ConfigError):
    """An impairment spec that does not parse or is out of range; the message says what is valid."""


@dataclass(frozen=True)
class LinkImpairment:
    """What happens to the messages of one link.

    Attributes:
        delay_s: Fixed one-way delay [s].
        jitter_s: Bound of the delay's random part [s].
        dist: "uniform" or "normal" (clipped to the bound).
        loss: Mean share of messages lost, in [0, 1].
        burst: Mean length of a loss burst [messages]; None: independent (Bernoulli) losses.
        dup: Share of messages delivered twice, in [0, 1].
        reorder: Whether a message may be delivered before an earlier one.
    """

    delay_s: float = 0.0
    jitter_s: float = 0.0
    dist: str = "uniform"
    loss: float = 0.0
    burst: float | None = None
    dup: float = 0.0
    reorder: bool = False

    @property
    def is_none(self) -> bool:
        return self.delay_s == 0 and self.jitter_s == 0 and self.loss == 0 and self.dup == 0

    @property
    def max_delay_s(self) -> float:
        return self.delay_s + self.jitter_s


@dataclass(frozen=True)
class Rule:
    """One spec: a link, whom it selects (None: any) and the fields it sets."""

    link: str
    src: int | None = None  # angle: the sending joint; per-joint links: the joint
    dst: int | None = None  # angle: the receiving joint
    values: dict[str, Any] = field(default_factory=dict)  # LinkImpairment field -> value

    def selects(self, link: str, src: int | None, dst: int | None) -> bool:
        return self.link == link and (self.src is None or self.src == src) and (self.dst is None or self.dst == dst)

    def to_dict(self) -> dict[str, Any]:
        return {"link": self.link, "src": self.src, "dst": self.dst, "values": dict(self.values)}

    @classmethod
    def from_dict(cls, d: Any) -> Rule:
        if not isinstance(d, dict) or set(d) != {"link", "src", "dst", "values"}:
            raise ImpairmentError(f"an impairment rule must be a map of link, src, dst, values; got {quoted(d)}")
        rule = cls(d["link"], d["src"], d["dst"], dict(d["values"]))
        _check_rule(rule)
        return rule


def resolve(rules: tuple[Rule, ...], link: str, src: int | None, dst: int | None) -> LinkImpairment:
    """The impairment of one link after every rule selecting it (in order); ImpairmentError if the
    combination is impossible (a loss that bursts of that length cannot reach)."""
    imp = LinkImpairment()
    for rule in rules:
        if rule.selects(link, src, dst):
            imp = replace(imp, **rule.values)
    _check_impairment(imp, f"{link} {'' if src is None else src}{'' if dst is None else f'->{dst}'}".strip())
    return imp


def concrete_links(joints: int) -> list[tuple[str, int | None, int | None]]:
    """Every link of an arm with ``joints`` joints, as Keys.link_of names them."""
    links: list[tuple[str, int | None, int | None]] = [(k, j, None) for k in PER_JOINT for j in range(joints)]
    links += [("angle", s, d) for s in range(joints) for d in range(joints) if s != d]
    return links + [("wrench", None, None), ("state", None, None)]


# --- parsing ---------------------------------------------------------------------------------

_DURATION = re.compile(r"^\s*([-+]?[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(us|ms|s)\s*$")
_UNIT = {"us": 1e-6, "ms": 1e-3, "s": 1.0}


def parse_duration(text: Any, what: str) -> float:
    """'20ms', '0.5 s', '250us' -> seconds. A unit is required (a bare 20 could be 20 ms or 20 s);
    a Python number given directly is taken as seconds."""
    if isinstance(text, int | float) and not isinstance(text, bool):
        value = float(text)
    else:
        m = _DURATION.match(str(text))
        if not m:
            raise ImpairmentError(
                f"{what} must be a duration with its unit (us, ms or s), e.g. 20ms; got {quoted(text)}"
            )
        value = float(m.group(1)) * _UNIT[m.group(2)]
    if not math.isfinite(value):
        raise ImpairmentError(f"{what} must be a finite duration, got {quoted(text)}")
    if value < 0:
        raise ImpairmentError(f"{what} must not be negative, got {quoted(text)}")
    return value


def parse_share(text: Any, what: str) -> float:
    """'5%' or '0.05' -> 0.05, within [0, 1]."""
    s = str(text).strip()
    try:
        value = float(s[:-1]) / 100.0 if s.endswith("%") else float(s)
    except ValueError:
        raise ImpairmentError(f"{what} must be a percentage (5%) or a fraction (0.05), got {quoted(text)}") from None
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise ImpairmentError(f"{what} must lie between 0 and 100 %, got {quoted(text)}")
    return value


def _parse_value(name: str, text: Any) -> tuple[str, Any]:
    if name == "delay":
        return "delay_s", parse_duration(text, "delay")
    if name == "jitter":
        return "jitter_s", parse_duration(text, "jitter")
    if name == "dist":
        if str(text) not in DISTS:
            raise ImpairmentError(f"dist {quoted(text)} is not a distribution; valid: {', '.join(DISTS)}")
        return "dist", str(text)
    if name == "loss":
        return "loss", parse_share(text, "loss")
    if name == "dup":
        return "dup", parse_share(text, "dup")
    if name == "burst":
        try:
            value = float(text)
        except (TypeError, ValueError):
            raise ImpairmentError(f"burst must be a mean burst length in messages (>= 1), got {quoted(text)}") from None
        if not (math.isfinite(value) and value >= 1.0):
            raise ImpairmentError(f"burst must be a mean burst length in messages (>= 1), got {quoted(text)}")
        return "burst", value
    if name == "reorder":
        s = str(text).strip().lower()
        if s in ("yes", "true", "1", "on"):
            return "reorder", True
        if s in ("no", "false", "0", "off"):
            return "reorder", False
        raise ImpairmentError(f"reorder must be yes or no, got {quoted(text)}")
    raise ImpairmentError(f"unknown impairment field {quoted(name)}; valid fields: {', '.join(FIELDS)}")


def _parse_selector(link: str, text: str | None) -> tuple[int | None, int | None]:
    def index(part: str) -> int | None:
        part = part.strip()
        if part == "*":
            return None
        if not part.isdigit():
            raise ImpairmentError(f"{link}: {quoted(part)} is not a joint index or *")
        return int(part)

    if text is None or text.strip() == "*":
        return None, None
    if link in PAIRED:
        if "->" not in text:
            raise ImpairmentError(
                f"the angle link's selector is SRC->DST (joint indices or *), e.g. 2->0; got {quoted(text)}"
            )
        a, b = text.split("->", 1)
        return index(a), index(b)
    if link in PER_JOINT:
        return index(text), None
    raise ImpairmentError(f"the {link} link has no selector (there is only one); got {quoted(text)}")


def parse_rule(spec: str) -> Rule:
    """Parse ``LINK[:SELECTOR]:FIELD=VALUE,...``."""
    parts = spec.split(":")
    if len(parts) not in (2, 3) or not parts[-1].strip():
        raise ImpairmentError(
            f"impairment {quoted(spec)} is not LINK[:SELECTOR]:FIELD=VALUE,...; links: "
            f"{', '.join(LINKS)}; fields: {', '.join(FIELDS)}"
        )
    link = parts[0].strip()
    if link not in LINKS:
        raise ImpairmentError(
            f"impairment {quoted(spec)}: unknown link {quoted(link)}; valid links: {', '.join(LINKS)}"
        )
    src, dst = _parse_selector(link, parts[1] if len(parts) == 3 else None)
    values: dict[str, Any] = {}
    for item in parts[-1].split(","):
        if "=" not in item:
            raise ImpairmentError(
                f"impairment {quoted(spec)}: {quoted(item)} is not FIELD=VALUE; fields: {', '.join(FIELDS)}"
            )
        name, text = item.split("=", 1)
        key, value = _parse_value(name.strip(), text.strip())
        values[key] = value
    rule = Rule(link, src, dst, values)
    _check_rule(rule)
    return rule


def _check_rule(rule: Rule) -> None:
    if rule.link not in LINKS:
        raise ImpairmentError(f"unknown link {quoted(rule.link)}; valid links: {', '.join(LINKS)}")
    known = {f.name for f in fields(LinkImpairment)}
    bad = set(rule.values) - known
    if bad:
        raise ImpairmentError(f"unknown impairment fields {sorted(bad)}; valid: {', '.join(FIELDS)}")
    _check_impairment(replace(LinkImpairment(), **rule.values), rule.link)


def _check_impairment(imp: LinkImpairment, where: str) -> None:
    if imp.burst is not None and imp.loss >= imp.burst / (imp.burst + 1.0):
        raise ImpairmentError(
            f"{where}: loss {100 * imp.loss:g} % cannot be reached with bursts of {imp.burst:g} "
            f"messages (at most {100 * imp.burst / (imp.burst + 1):.0f} %)"
        )


def parse_rules_file(path: Path) -> list[Rule]:
    """Rules from a YAML or JSON file: a list of maps (link, selector, and fields), or {impairments: [...]}.

    Values are written as on the command line, durations with their unit (``delay: 10ms``).
    """
    try:
        text = path.read_text()
    except OSError as exc:
        raise ImpairmentError(f"cannot read the impairment file {path}: {exc}") from None
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            data = load_yaml(text)
    except Exception as exc:  # json or yaml syntax: either way the file is refused with the parser's words
        raise ImpairmentError(f"{path} is not valid {'JSON' if path.suffix == '.json' else 'YAML'}: {exc}") from None
    if isinstance(data, dict) and set(data) == {"impairments"}:
        data = data["impairments"]
    if not isinstance(data, list):
        raise ImpairmentError(f"{path}: expected a list of impairments (or a map with the key impairments)")
    rules = []
    for i, entry in enumerate(data):
        if not isinstance(entry, dict) or "link" not in entry:
            raise ImpairmentError(f"{path}: entry {i} must be a map with at least a link, got {quoted(entry)}")
        entry = dict(entry)
        link = str(entry.pop("link"))
        selector = entry.pop("selector", None)
        spec_fields = ",".join(f"{k}={v}" for k, v in entry.items())
        if not spec_fields:
            raise ImpairmentError(f"{path}: entry {i} ({link}) sets no field; fields: {', '.join(FIELDS)}")
        spec = f"{link}:{selector}:{spec_fields}" if selector is not None else f"{link}:{spec_fields}"
        try:
            rules.append(parse_rule(spec))
        except ImpairmentError as exc:
            raise ImpairmentError(f"{path}: entry {i}: {exc}") from None
    return rules


# --- fates ---------------------------------------------------------------------------------------


class Stream:
    """The fates of the messages of one link (one sender, one receiver), drawn in the order they come.

    The generator is seeded from (seed, link, src, dst) alone, so a link's fates do not
    depend on what happens on other links or on the wall clock.
    """

    def __init__(self, imp: LinkImpairment, seed: int, name: str) -> None:
        self.imp = imp
        self.rng = random.Random(f"{seed}/{name}")
        self.bad = False  # Gilbert-Elliott state
        if imp.burst is not None and imp.loss > 0:
            self.p_leave_bad = 1.0 / imp.burst
            self.p_enter_bad = imp.loss * self.p_leave_bad / (1.0 - imp.loss)
        self.sent = self.delivered = self.dropped = self.duplicated = self.late = 0

    def _jitter(self) -> float:
        j = self.imp.jitter_s
        if j == 0:
            return 0.0
        if self.imp.dist == "normal":
            return max(-j, min(j, self.rng.gauss(0.0, j / 3.0)))
        return self.rng.uniform(-j, j)

    def _lost(self) -> bool:
        imp = self.imp
        if imp.loss == 0:
            return False
        if imp.burst is None:
            return self.rng.random() < imp.loss
        r = self.rng.random()
        self.bad = (r >= self.p_leave_bad) if self.bad else (r < self.p_enter_bad)
        return self.bad

    def fate(self) -> list[float]:
        """Delays [s] of the copies of the next message that are delivered (empty: lost)."""
        self.sent += 1
        if self._lost():
            self.dropped += 1
            return []
        delays = [max(0.0, self.imp.delay_s + self._jitter())]
        if self.imp.dup > 0 and self.rng.random() < self.imp.dup:
            self.duplicated += 1
            delays.append(max(0.0, self.imp.delay_s + self._jitter()))
        return delays

    def counts(self) -> dict[str, int]:
        return {
            "sent": self.sent,
            "delivered": self.delivered,
            "dropped": self.dropped,
            "duplicated": self.duplicated,
            "late": self.late,
        }
