"""Configuration: profiles merge in order, --set applies last, every problem names key and file."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from susano_ai.config import (
    CONFIG_DIR,
    FIELDS_DIR,
    ConfigError,
    field_profile_names,
    load_config,
    profile_names,
)
from susano_ai.tick.goals import FORMATION_KEYS

SIM = CONFIG_DIR / "sim.toml"


def test_sim_profile_loads_everything_on_loopback() -> None:
    cfg = load_config([SIM])
    assert cfg.vision.interface == "127.0.0.1"
    assert cfg.team.color == "blue"
    assert cfg.geometry.name == "div-a-2026"
    assert cfg.geometry.penalty_width == 3600.0


def test_later_files_and_overrides_win(tmp_path: Path) -> None:
    extra = tmp_path / "extra.toml"
    extra.write_text('[vision]\nport = 10020\n[field]\nprofile = "div-a-2019"\n')
    cfg = load_config([SIM, extra], ["vision.port=10021", "team.color=yellow"])
    assert cfg.vision.port == 10021
    assert cfg.team.color == "yellow"
    assert cfg.geometry.penalty_width == 2400.0
    assert cfg.vision.interface == "127.0.0.1"  # untouched keys survive the merge


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("vision.port=abc", "--set vision.port=abc: vision.port: expected an integer"),
        ("vision.port=70000", "vision.port: 70000 is above the maximum 65535"),
        ("team.color=red", "team.color: expected one of 'blue', 'yellow'"),
        ("vison.port=1", "unknown section or key 'vison'"),
        ("vision.prot=1", "unknown key 'vision.prot'"),
        ("field.profile=div-c", "no field profile 'div-c'"),
        ("tick.period_ms=inf", "expected a finite number"),
        ("radio.api_mode=3", "radio.api_mode: 3 is above the maximum 2"),
        ("novalue", "expected KEY=VALUE"),
    ],
)
def test_bad_overrides_name_the_key(override: str, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_config([SIM], [override])
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_bad_file_names_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[vision]\nport = 'x'\n")
    with pytest.raises(ConfigError) as info:
        load_config([SIM, bad])
    assert str(info.value).startswith(f"{bad}: vision.port: expected an integer")
    broken = tmp_path / "broken.toml"
    broken.write_text("[vision\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config([broken])
    with pytest.raises(ConfigError, match="no such config file"):
        load_config([tmp_path / "missing.toml"])


def test_team_is_required() -> None:
    with pytest.raises(ConfigError, match=r"missing key 'team\.color'"):
        load_config([])


def test_field_profiles_are_data() -> None:
    assert {"div-a-2026", "div-b-2026", "div-a-2019"} <= set(field_profile_names())
    b = load_config([SIM], ["field.profile=div-b-2026"]).geometry
    assert (b.length, b.width, b.penalty_width, b.penalty_depth) == (9000, 6000, 2000, 1000)


def test_config_is_frozen_and_plain() -> None:
    cfg = load_config([SIM])
    with pytest.raises(AttributeError):
        cfg.vision.port = 1  # type: ignore[misc]
    plain = cfg.to_dict()
    assert plain["vision"]["port"] == 10006
    assert plain["recording"]["dir"] == "recordings"


def test_config_round_trips_through_plain_data() -> None:
    from susano_ai.config import config_from_dict

    cfg = load_config([SIM], ["vision.port=10020", "field.profile=div-b-2026"])
    again = config_from_dict(cfg.to_dict())
    assert again == cfg
    with pytest.raises(ConfigError, match="no field geometry"):
        config_from_dict({k: v for k, v in cfg.to_dict().items() if k != "geometry"})


def test_shipped_profiles_by_name_from_any_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # nowhere near the repository's config/
    assert {"default", "match", "sim", "sim-slippery"} <= set(profile_names())
    assert load_config(["sim"]) == load_config([SIM])
    assert (
        load_config(["sim", "sim-slippery"]).sim.friction_accel
        < load_config([SIM]).sim.friction_accel
    )
    assert load_config(["match"]).sources[-1] == str(CONFIG_DIR / "match.toml")
    with pytest.raises(ConfigError) as info:
        load_config(["nope"])
    assert "profile 'nope': no such shipped profile (shipped: default, match, sim" in str(
        info.value
    )


def test_profile_paths_are_relative_to_the_current_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.toml").write_text('[team]\ncolor = "yellow"\n[field]\nprofile = "f.toml"\n')
    (tmp_path / "f.toml").write_text((FIELDS_DIR / "div-b-2026.toml").read_text())
    cfg = load_config(["sim", "mine.toml"])
    assert cfg.team.color == "yellow" and cfg.geometry.length == 9000
    assert cfg.sources[-1] == "mine.toml"
    # config/sim.toml is a path: from here it does not exist, and the error says what to do.
    with pytest.raises(ConfigError) as info:
        load_config(["config/sim.toml"])
    message = str(info.value)
    assert message.startswith(f"config/sim.toml: no such config file in {tmp_path}")
    assert "named without folder or .toml: default, match, sim" in message


def test_a_file_that_is_not_utf8_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "latin.toml"
    bad.write_bytes(b'[team]\ncolor = "blue"\n# caf\xe9\n')
    with pytest.raises(ConfigError) as info:
        load_config([SIM, bad])
    assert str(info.value) == f"{bad}: not UTF-8 text (byte 0xe9 on line 3); TOML files are UTF-8"


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("vision.interface=eth0", "vision.interface: 'eth0' is not an IPv4 address"),
        ('vision.interface="127.1"', "vision.interface: '127.1' is not an IPv4 address"),
        ('referee.interface="1.2.3.256"', "referee.interface: '1.2.3.256' is not an IPv4"),
        ('vision.group="224.5.23"', "vision.group: '224.5.23' is not an IPv4 address"),
        ('vision.group="127.0.0.1"', "vision.group: '127.0.0.1' is not a multicast group"),
        ('referee.group="240.0.0.1"', "referee.group: '240.0.0.1' is not a multicast group"),
        ("team.robot_ids=[3,4,3]", "team.robot_ids: robot id 3 is given twice (at 0 and 2)"),
        ("goals.formations.Stop=[[0,0]]", "unknown key 'goals.formations.Stop' (known: default,"),
        (
            "goals.formations.halt=[[1,2],[3,4],[1,2]]",
            "goals.formations.halt: spot [1.0, 2.0] is given twice (at 0 and 2)",
        ),
    ],
)
def test_addresses_ids_and_formations_are_checked(override: str, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_config([SIM], [override])
    text = str(info.value)
    assert text.startswith(f"--set {override}: ") and message in text
    assert "\n" not in text


def test_every_formation_key_the_goals_know_is_accepted() -> None:
    spots = ", ".join(f"{k} = [[{-100.0 * i}, 0.0]]" for i, k in enumerate(FORMATION_KEYS))
    cfg = load_config([SIM], [f"goals.formations={{{spots}}}"])
    assert set(cfg.goals.formations) == set(FORMATION_KEYS)


def test_the_interface_is_checked_against_this_machine() -> None:
    from susano_ai.service.preflight import check_interface, check_interfaces

    check_interfaces(load_config([SIM]))  # 127.0.0.1: this machine's, the group joins there
    check_interface("vision", "224.5.23.2", "0.0.0.0")  # the kernel chooses: nothing to try
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.bind(("203.0.113.77", 0))
        pytest.skip("203.0.113.77 is an address of this machine")
    except OSError:
        pass
    finally:
        probe.close()
    with pytest.raises(ConfigError, match=r"vision\.interface: '203\.0\.113\.77' is not an addr"):
        check_interface("vision", "224.5.23.2", "203.0.113.77")
    cfg = load_config([SIM], ['referee.interface="203.0.113.77"'])
    check_interfaces(cfg)  # the referee is off in the sim profile: not joined, not checked
    with pytest.raises(ConfigError, match=r"referee\.interface"):
        check_interfaces(
            load_config([SIM], ['referee.interface="203.0.113.77"', "referee.enabled=true"])
        )
