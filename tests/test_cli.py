"""Bad input never produces a traceback: one line naming the problem, exit status 2."""
import pytest

BAD_INPUT = [
    (["run", "--net", "atlantis"], "unknown network 'atlantis'"),
    (["run", "--net", "intersection", "--route", "nowhere"], "unknown route 'nowhere'"),
    (["run", "--planner", "teleporter"], "unknown planner 'teleporter'"),
    (["run", "--seed", "abc"], "--seed 'abc'"),
    (["run", "--seed", "-3"], "--seed '-3'"),
    (["run", "--seed", "5-2"], "--seed '5-2': the range 5-2 runs backwards"),
    (["run", "--duration", "-5"], "--duration must be a positive finite number"),
    (["run", "--duration", "nan"], "--duration must be a positive finite number"),
    (["run", "--replan-period", "soon"], "--replan-period 'soon' is not a number"),
    (["run", "--net", "missing/dir/scenario.sumocfg"], "missing/dir/scenario.sumocfg: file not found"),
    (["run", "--bogus"], "unrecognized arguments: --bogus"),
]


@pytest.mark.parametrize("args,message", BAD_INPUT, ids=[" ".join(a) for a, _ in BAD_INPUT])
def test_bad_input_is_one_line_and_exit_2(cli, args, message):
    result = cli(*args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert lines[0].startswith("sumo-drive: error: ") and "argument " not in lines[0]  # one format, the option once
    assert "Traceback" not in result.stderr


def test_malformed_routes_yaml_names_file_and_line(cli, tmp_path):
    net = tmp_path / "broken"
    net.mkdir()
    (net / "broken.sumocfg").write_text("<configuration/>")
    (net / "routes.yaml").write_text("routes:\n  a: {edges: [x, y]\n  b: [\n")
    result = cli("run", "--net", "broken", env={"SUMO_DRIVE_NETS": str(tmp_path)})
    assert result.returncode == 2
    assert "routes.yaml:" in result.stderr and "invalid YAML" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_malformed_sumocfg_names_file_and_line(cli, tmp_path):
    cfg = tmp_path / "bad.sumocfg"
    cfg.write_text("<configuration>\n  <input>\n    <net-file value='x.net.xml'/>\n</configuration>\n")
    result = cli("run", "--net", str(cfg), "--route", "auto")
    assert result.returncode == 2
    assert f"{cfg}:4" in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_sumocfg_with_missing_net_file(cli, tmp_path):
    cfg = tmp_path / "nonet.sumocfg"
    cfg.write_text("<configuration><input><net-file value='absent.net.xml'/></input></configuration>\n")
    result = cli("run", "--net", str(cfg), "--route", "auto")
    assert result.returncode == 2 and "absent.net.xml" in result.stderr


def test_nets_lists_every_bundled_network(cli):
    result = cli("nets")
    assert result.returncode == 0
    for name in ("intersection", "arterial", "highway", "grid", "roundabout"):
        assert name in result.stdout


def test_a_network_file_that_is_not_a_network_is_refused_before_sumo_starts(cli, tmp_path):
    cfg = tmp_path / "broken.sumocfg"
    cfg.write_text("<configuration><input><net-file value='broken.net.xml'/></input></configuration>\n")
    (tmp_path / "broken.net.xml").write_text("<net>no lanes here</net>\n")
    result = cli("run", "--net", str(cfg), "--route", "auto")
    assert result.returncode == 2 and "the network has no lanes" in result.stderr
    (tmp_path / "broken.net.xml").write_text("<routes/>\n")
    result = cli("run", "--net", str(cfg), "--route", "auto")
    assert result.returncode == 2 and "not a SUMO network" in result.stderr


def test_sumo_drive_alone_prints_help_and_drives_nothing(cli):
    result = cli()
    assert result.returncode == 0 and result.stdout.startswith("usage: sumo-drive")
    for command in ("run", "attach", "nets", "render", "eval"):
        assert command in result.stdout
    assert "driving" not in result.stderr


def _subparsers():
    import argparse

    from sumo_drive.cli import build_parser
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def test_every_help_shows_every_default_and_choice():
    import argparse

    from sumo_drive.commands.common import HelpFormatter
    for name, parser in _subparsers().items():
        text = parser.format_help()
        for action in parser._actions:
            if action.option_strings and action.default not in (None, False, argparse.SUPPRESS):
                assert "default" in HelpFormatter(name)._get_help_string(action) % vars(action), (name, action.dest)
            for choice in action.choices or ():
                assert str(choice) in text, (name, action.dest, choice)


def test_run_help_names_every_planner():
    from agent.planners import PLANNER_NAMES
    text = " ".join(_subparsers()["run"].format_help().split())
    assert all(name in text for name in PLANNER_NAMES) and "(default: rule)" in text and "(default: 60.0)" in text


def test_nets_piped_keeps_each_route_on_one_whole_line(cli):
    from agent.networks import bundled_networks
    result = cli("nets")
    rows = [line for line in result.stdout.splitlines() if line.startswith("│")]
    routes = [(name, route) for name, net in bundled_networks().items() for route in net.routes.values()]
    assert len(rows) == len(routes)  # not one wrapped line
    for row, (_, route) in zip(rows, routes):
        assert f" {route.name} " in row and route.description in row
