"""Synthetic planar chains of N joints (``chain2`` … ``chain28``), for measuring how a step's cost grows with N.

A chain is made like planar3r: revolute joints about the world y axis in the
vertical x-z plane under gravity, links of equal length 1.1/N m and mass
6/N kg (the arm keeps planar3r's reach and weight whatever N), the same
armature, damping, friction and first-order actuator. Its task is (x, z) for
two joints and (x, z, phi, q3, …, q_{N-1}) beyond: the tip's position and
angle, then each further joint's own angle, so the Jacobian stays square and
well conditioned at the default posture.

The model file is written, deterministically, into the model cache (dicontrol.model.model_cache) on first use;
every process (and every host) that asks for the same N writes the same bytes.
"""

from __future__ import annotations

import re
from pathlib import Path

MIN_JOINTS, MAX_JOINTS = 2, 28
# The default damping's ratio: critical damping of the task at the tip asks the light distal links of a long
# chain for more damping than a 1 kHz loop with a step's latency can carry (in lockstep, chains of nine joints and
# more went unstable within 3 s with the drives, twelve and more with the agent split); this ratio keeps
# every chain of MIN_JOINTS..MAX_JOINTS stable (tests/model/test_chain_model.py).
CHAIN_DAMPING_RATIO = 0.02
NAME = re.compile(r"chain(\d+)")


def is_chain(name: str) -> bool:
    return NAME.fullmatch(name) is not None


def chain_joints(name: str) -> int:
    """N of ``chainN``; ValueError if the name is not one or N is out of range."""
    m = NAME.fullmatch(name)
    if m is None:
        raise ValueError(f"{name!r} is not a chain name (chainN)")
    n = int(m.group(1))
    if not MIN_JOINTS <= n <= MAX_JOINTS:
        raise ValueError(f"{name}: a chain has {MIN_JOINTS}..{MAX_JOINTS} joints, not {n}")
    return n


def chain_q0(n: int) -> tuple[float, ...]:
    """Default posture [rad], shape (n,): planar2r's or planar3r's, then 0.1 rad per further joint."""
    return (0.5, -1.3) if n == 2 else (0.5, -1.2, 0.6) + (0.1,) * (n - 3)


def chain_task(n: int) -> tuple[str, ...]:
    return ("x", "z") if n == 2 else ("x", "z", "phi") + tuple(f"q{i}" for i in range(3, n))


def chain_stiffness(n: int) -> tuple[float, ...]:
    """Default task stiffness: 400, 250 N/m; 15 N m/rad about the tip; 20 N m/rad per further joint."""
    return (400.0, 250.0) if n == 2 else (400.0, 250.0, 15.0) + (20.0,) * (n - 3)


def chain_mjcf(n: int) -> str:
    """The MJCF text of an n-joint chain (SI units)."""
    length, mass = 1.1 / n, 6.0 / n
    inertia = mass * length * length / 12.0
    lines = [
        f"<!-- chain{n}: synthetic planar chain for benchmarks (dicontrol/model/chain_model.py). -->",
        f'<mujoco model="chain{n}">',
        '  <compiler angle="radian" autolimits="true"/>',
        '  <option timestep="0.0005" gravity="0 0 -9.81" integrator="implicitfast"/>',
        "  <default>",
        '    <joint type="hinge" axis="0 1 0" armature="0.02" damping="0.3" frictionloss="0.4"/>',
        '    <geom type="capsule" size="0.02" contype="0" conaffinity="0"/>',
        "  </default>",
        "  <worldbody>",
    ]
    indent = "    "
    for i in range(n):
        pos = "0 0 1.0" if i == 0 else f"{length:.6g} 0 0"
        lines += [
            f'{indent}<body name="link{i + 1}" pos="{pos}">',
            f'{indent}  <joint name="j{i + 1}"/>',
            f'{indent}  <inertial pos="{length / 2:.6g} 0 0" mass="{mass:.6g}" '
            # about the link's own axis: small, but within the triangle inequality for the shortest links
            f'diaginertia="{min(0.0005 * mass, inertia):.6g} {inertia:.6g} {inertia:.6g}"/>',
            f'{indent}  <geom fromto="0 0 0 {length:.6g} 0 0"/>',
        ]
        indent += "  "
    lines.append(f'{indent}<site name="ee" pos="{length:.6g} 0 0"/>')
    for _ in range(n):
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines += ["  </worldbody>", "  <actuator>"]
    for i in range(n):
        limit = 80.0 * (n - i) / n + 10.0
        lines.append(
            f'    <general name="m{i + 1}" joint="j{i + 1}" dyntype="filter" dynprm="0.002" gainprm="1" '
            f'biasprm="0 0 0" forcerange="-{limit:.6g} {limit:.6g}"/>'
        )
    lines += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(lines)


def chain_model_path(n: int) -> Path:
    """Write the n-joint chain's MJCF into the cache folder (once) and return its path."""
    from dicontrol.model.model_cache import cache_folder, write_atomic

    path = cache_folder() / f"chain{n}.xml"
    write_atomic(path, chain_mjcf(n).encode())
    return path
