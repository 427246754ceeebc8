"""--environment specifications: what they mean, and every bad one refused with the reason."""

import pytest

from coupler.contact import contact_force
from dicontrol.common.errors import ConfigError
from dicontrol.model.surfaces import WALL_THICKNESS, parse_surface, parse_surfaces


def test_wall_as_in_the_documentation():
    """wall:normal=-x,offset=0.52 is the plane x = 0.52 facing -x, solid where x > 0.52."""
    s = parse_surface("wall:normal=-x,offset=0.52,stiffness=20000,damping=50,friction=0.3")
    assert (s.kind, s.normal, s.offset, s.stiffness, s.damping, s.friction) == ("wall", "-x", 0.52, 2e4, 50.0, 0.3)
    assert s.normal_vector() == (-1.0, 0.0, 0.0)
    assert s.penetration((0.52, 0.0, 0.0), 0.005) == pytest.approx(0.005)  # centre on the plane: a radius deep
    assert s.penetration((0.50, 0.0, 0.0), 0.005) == pytest.approx(-0.015)  # 2 cm in front: a 15 mm gap
    assert s.centre[0] == pytest.approx(0.52 + WALL_THICKNESS / 2)  # the slab is behind the surface


def test_table_and_defaults():
    """table:height=0.1 is the plane z = 0.1 facing +z, rigid and undamped by default; a normal without a sign is +."""
    s = parse_surface("table:height=0.1")
    assert (s.normal, s.offset, s.stiffness, s.damping) == ("+z", 0.1, None, 0.0)
    assert s.penetration((0.3, 0.2, 0.104), 0.005) == pytest.approx(0.001)
    assert parse_surface("wall:normal=y,offset=-0.3").normal == "+y"


def test_box():
    """A box specification gives its centre, its size and its own stiffness, and no single normal."""
    s = parse_surface("box:x=0.5,y=0,z=0.2,sx=0.1,sy=0.2,sz=0.3,stiffness=5000")
    assert (s.centre, s.size, s.normal, s.stiffness) == ((0.5, 0.0, 0.2), (0.1, 0.2, 0.3), None, 5000.0)


@pytest.mark.parametrize(
    "text, reason",
    [
        ("shelf:height=1", "unknown kind 'shelf'"),
        ("wall:offset=0.5", "wall needs normal"),
        ("wall:normal=-w,offset=0.5", "normal must be one of"),
        ("wall:normal=-x,offset=0.5,stiffness=-1", "stiffness must be in (0, 1e+07]"),
        ("wall:normal=-x,offset=0.5,stiffness=0", "stiffness must be in (0, 1e+07]"),
        ("wall:normal=-x,offset=nan", "offset must be in"),
        ("wall:normal=-x,offset=0.5,damping=abc", "damping must be a number"),
        ("wall:normal=-x,offset=0.5,height=2", "wall has no field 'height'"),
        ("wall:normal=-x,offset=0.5,offset=0.6", "offset is given twice"),
        ("wall:normal=-x,offset", "is not FIELD=VALUE"),
        ("box:x=0,y=0,z=0,sx=0,sy=1,sz=1", "sx must be in (0, 20]"),
        ("table:height=0,friction=-0.1", "friction must be in [0, 10]"),
    ],
)
def test_refused_with_the_reason(text, reason):
    """Each bad specification is refused with the reason, quoting the specification."""
    with pytest.raises(ConfigError, match=None) as err:
        parse_surface(text)
    assert reason in str(err.value) and text in str(err.value)


def test_configuration_refuses_a_bad_list():
    """A configuration whose environment is not a list of specifications is refused."""
    with pytest.raises(ConfigError, match="must be a list of specifications"):
        parse_surfaces([1.0])  # type: ignore[list-item]


def test_the_contact_force_is_two_springs_in_series():
    """A rigid surface takes the arm's whole stiffness and no penetration; an equal spring halves the force."""
    assert contact_force(400.0, None, 0.01) == (4.0, 0.0)
    force, depth = contact_force(400.0, 400.0, 0.01)
    assert force == pytest.approx(2.0) and depth == pytest.approx(0.005)
