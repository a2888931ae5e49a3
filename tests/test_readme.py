"""The README as a newcomer reads it: its Python examples run as they are written, its
`drake-srs simulate` commands name scenarios (and --set keys) that load, and its table of
metrics.json names every key a run writes (issue 12, item 6)."""

import json
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
TEXT = README.read_text()
EXAMPLES = re.findall(r"```python\n(.*?)```", TEXT, flags=re.DOTALL)
SIMULATE_COMMANDS = [line.split(" #")[0].strip() for block in re.findall(r"```sh\n(.*?)```", TEXT, flags=re.DOTALL)
                     for line in block.splitlines() if line.startswith("drake-srs simulate")]
NAMED_BY_OBJECT = ("min_clearance_per_object_m",)
"""metrics.json's keys whose own keys are the scenario's object names (not in the table)."""


def test_the_readme_has_examples():
    assert len(EXAMPLES) >= 2


@pytest.mark.parametrize("index", range(len(EXAMPLES)))
def test_readme_example_runs(index, capsys):
    exec(compile(EXAMPLES[index], f"README.md example {index + 1}", "exec"), {})


def test_the_readme_shows_a_scenario_file_of_ones_own():
    assert any("examples/my.scenarios.yaml:mine" in command for command in SIMULATE_COMMANDS)


@pytest.mark.parametrize("command", SIMULATE_COMMANDS)
def test_readme_simulate_command_loads_its_scenario(command, monkeypatch):
    """The scenario and the overrides of the command as written, from the repository's root
    (FILE paths are relative to it); the run itself is test_cli's and test_diagram's."""
    from drake_srs.cli import parser
    from drake_srs.scenario import load_scenario

    monkeypatch.chdir(ROOT)
    args = parser().parse_args(shlex.split(command)[1:])
    scenario = load_scenario(args.scenario, list(args.set) + (["avoidance=false"] if args.no_avoidance else []))
    assert scenario.duration_s > 0


def metrics_table() -> dict[str, str]:
    """key -> the rest of its row, of the README's table of metrics.json."""
    start = TEXT.index("**metrics.json**")
    rows = re.findall(r"^\| `([a-z0-9_]+)` \|(.*)\|$", TEXT[start:TEXT.index("\n\n", TEXT.index("| key |", start))],
                      flags=re.MULTILINE)
    return dict(rows)


def test_the_metrics_table_names_every_key_a_run_writes(tmp_path):
    from drake_srs.scenario import load_scenario
    from drake_srs.simulation import simulate

    scenario = load_scenario(str(ROOT / "examples/my.scenarios.yaml:mine"), ["duration_s=0.05"])
    simulate(scenario, tmp_path / "run", replay=False, progress=None, camera="in_process", plots=False)
    written = json.loads((tmp_path / "run" / "metrics.json").read_text())
    table = metrics_table()
    missing = [key for key in written if key not in table]
    assert not missing, f"README's metrics.json table lacks {missing}"
    stale = [key for key in table if key not in written]
    assert not stale, f"README's metrics.json table names keys a run does not write: {stale}"
    for key, value in written.items():  # a section's own keys are named in its row
        if isinstance(value, dict) and key not in NAMED_BY_OBJECT:
            unnamed = [inner for inner in value if f"`{inner}`" not in table[key]]
            assert not unnamed, f"README's metrics.json table: the row of {key} does not name {unnamed}"
