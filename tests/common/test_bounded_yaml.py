"""Every YAML dic reads goes through one reader: no aliases (an alias bomb is refused before it expands), no text
over the cap, and refusals that quote at most a few hundred characters of a value."""

import pytest
import yaml

from dicontrol.cli.main import build_parser
from dicontrol.common.bounded_yaml import MAX_YAML_BYTES, YamlRefused, load_yaml
from dicontrol.common.errors import DicError, quoted
from dicontrol.config.impairments import parse_rules_file
from dicontrol.options.options_file import file_arguments
from dicontrol.studies.study_file import load_study

# A few hundred bytes that a plain safe_load expands into 9**6 strings.
BOMB = "\n".join(
    ["a: &a [" + ",".join(["x"] * 9) + "]"]
    + [f"{chr(98 + i)}: &{chr(98 + i)} [" + ",".join([f"*{chr(97 + i)}"] * 9) + "]" for i in range(5)]
)


def test_the_reader_refuses_an_alias_and_a_text_over_the_cap_and_reads_the_rest():
    """An alias, at its line; a text one byte over MAX_YAML_BYTES; nesting too deep to read; each a YAMLError as a
    syntax error is; plain YAML reads as safe_load reads it."""
    assert len(BOMB) < 500 and len(str(yaml.safe_load(BOMB))) > 1_000_000  # what it would have been
    with pytest.raises(YamlRefused, match="an alias .* at line 2"):
        load_yaml(BOMB)
    with pytest.raises(YamlRefused, match=f"more than the {MAX_YAML_BYTES:,}"):
        load_yaml("#" * (MAX_YAML_BYTES + 1))
    with pytest.raises(yaml.YAMLError):
        load_yaml("a: [1, 2")
    with pytest.raises(YamlRefused, match="nested too deeply"):  # 10 kB of brackets, not a RecursionError
        load_yaml("[" * 5000 + "]" * 5000)
    text = "robot: planar3r\nstiffness: [400, 250.5, 15]\nopts: {pd-loop: drive}\n"
    assert load_yaml(text) == yaml.safe_load(text)
    with pytest.raises(yaml.constructor.ConstructorError):  # safe tags only
        load_yaml("x: !!python/object/apply:os.system ['true']")


@pytest.mark.parametrize("kind", ["options", "impairments", "study"])
def test_every_file_reader_refuses_an_alias_bomb_in_a_short_message(tmp_path, kind):
    """An options file, an impairment file and a study file holding the bomb: each refused naming the alias, in a
    message of a few hundred characters."""
    path = tmp_path / f"{kind}.yaml"
    path.write_text(BOMB)
    read = {
        "options": lambda: file_arguments(path, build_parser()),
        "impairments": lambda: parse_rules_file(path),
        "study": lambda: load_study(path),
    }[kind]
    with pytest.raises(DicError, match="an alias") as refused:
        read()
    assert len(str(refused.value)) < 500


def test_a_refusal_quotes_at_most_a_few_hundred_characters_of_a_value():
    """quoted(): the repr, whole when short, cut at 200 characters and saying how long it was when not."""
    assert quoted("drive") == "'drive'"
    value = list(range(100_000))
    long = quoted(value)
    assert len(long) < 260 and long.startswith("[0, 1, 2") and long.endswith(f"({len(repr(value)):,} characters)")
