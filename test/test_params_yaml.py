"""Tyre parameter YAML: the ROS 2 parameter file the node reads and `fit` writes."""

from __future__ import annotations

import os
import textwrap

import numpy as np
import pytest

from tire_enveloping.model import ParameterError, load_params, save_params
from tire_enveloping.model.params import all_infos, dump_params

from helpers import CONFIG

CONTRACT_EXAMPLE = """\
/**:
  ros__parameters:
    tire.unloaded_radius: 0.3          # R0 [m]
    tire.vertical_stiffness: 202414.7  # C_z0 [N/m]
    tire.nominal_load: 4400.0          # F_z0 [N]
    tire.q_fz1: 12.83
    tire.q_fz2: 8.31
    tire.q_ra1: 0.68
    tire.q_ra2: 0.55
    cam.a_e: 0.4320                    # ellipse half length [m]
    cam.b_e: 0.2497                    # ellipse half height [m]
    cam.c_e: 1.5183                    # ellipse power [-]
    cam.p_ls: 0.7560                   # tandem base factor [-]
    softening.enabled: true
    softening.a: 5.2885
    softening.b: 4.3459
    softening.c: 2.7453
    softening.d_kz: 198120.0           # initial D_kz [N/m]
"""


def write(tmp_path, text, name="t.yaml"):
    f = tmp_path / name
    f.write_text(textwrap.dedent(text))
    return f


def test_contract_example_loads_with_documented_defaults(tmp_path):
    p = load_params(write(tmp_path, CONTRACT_EXAMPLE))
    assert p.cam.a_e == 0.432 and p.softening.enabled and p.softening.form == "thesis"
    assert p.enveloping.algorithm == "fast" and p.enveloping.loop == "fixed_point"


def test_shipped_tyre_a_equals_the_contract_example(tmp_path):
    assert load_params(CONFIG / "tire_a.yaml") == load_params(write(tmp_path, CONTRACT_EXAMPLE))


def test_save_then_load_gives_equal_parameters(tmp_path):
    p = load_params(CONFIG / "tire_b.yaml").with_values(**{"cam.a_e": 0.1 + 0.2, "softening.deadband": 1e-5})
    save_params(p, tmp_path / "out.yaml", header="fitted")
    assert load_params(tmp_path / "out.yaml") == p


def test_nested_keys_equal_dotted_keys(tmp_path):
    dotted = load_params(write(tmp_path, CONTRACT_EXAMPLE))
    nested = CONTRACT_EXAMPLE.replace(
        "    softening.enabled: true\n    softening.a: 5.2885\n    softening.b: 4.3459\n    softening.c: 2.7453\n",
        "    softening:\n      enabled: true\n      a: 5.2885\n      b: 4.3459\n      c: 2.7453\n",
    )
    assert "softening:\n" in nested
    assert load_params(write(tmp_path, nested, "n.yaml")) == dotted


def test_exponent_without_a_dot_reads_as_a_number_as_ros_does(tmp_path):
    p = load_params(write(tmp_path, CONTRACT_EXAMPLE + "    softening.deadband: 1e-5\n"))
    assert p.softening.deadband == 1e-5


@pytest.mark.parametrize("key", ["tire.q_fz2", "cam.p_ls"])
def test_missing_required_key_is_named(tmp_path, key):
    text = "\n".join(ln for ln in CONTRACT_EXAMPLE.splitlines() if not ln.strip().startswith(key + ":"))
    with pytest.raises(ParameterError, match=f"missing required parameter '{key}'"):
        load_params(write(tmp_path, text))


@pytest.mark.parametrize("key", ["cam.a_ee", "softening.recovery", "tire.mass"])
def test_unknown_key_under_a_model_prefix_is_named(tmp_path, key):
    with pytest.raises(ParameterError, match=f"unknown parameter '{key}'"):
        load_params(write(tmp_path, CONTRACT_EXAMPLE + f"    {key}: 1.0\n"))


def test_unknown_top_level_prefix_is_named(tmp_path):
    with pytest.raises(ParameterError, match="unknown parameter 'softenning.a'"):
        load_params(write(tmp_path, CONTRACT_EXAMPLE + "    softenning.a: 1.0\n"))


def test_node_keys_are_accepted_by_the_model_loader_and_stay_out_of_the_model(tmp_path):
    node_keys = "    qos.wheel_center: best_effort\n    node.warn_throttle: 2.0\n    use_sim_time: true\n"
    p = load_params(write(tmp_path, CONTRACT_EXAMPLE + node_keys))
    assert p == load_params(write(tmp_path, CONTRACT_EXAMPLE))
    flat = p.to_flat()
    assert not [k for k in flat if k.startswith(("qos.", "node.")) or k == "use_sim_time"]
    assert not [i.key for i in all_infos() if i.key.startswith(("qos.", "node.")) or i.key == "use_sim_time"]
    assert "qos.wheel_center" not in dump_params(p)


def test_out_of_range_value_is_named_with_its_range(tmp_path):
    with pytest.raises(ParameterError, match=r"'cam.c_e' = 0.5 is outside its range \[1.05, 20.0\]"):
        load_params(write(tmp_path, CONTRACT_EXAMPLE.replace("cam.c_e: 1.5183", "cam.c_e: 0.5")))


def test_a_yaml_without_the_3d_keys_loads_as_the_2d_model(tmp_path):
    """cam.n_width and tire.width are optional (CONTRACT.md "3D roads"): an old file without
    them is n_width 1 (the 2D model) with no tread width."""
    assert "n_width" not in CONTRACT_EXAMPLE and "width" not in CONTRACT_EXAMPLE
    p = load_params(write(tmp_path, CONTRACT_EXAMPLE))
    assert p.cam.n_width == 1 and p.tire.width == 0.0
    assert "cam.n_width: 1 " in dump_params(p) and "tire.width: 0.0 " in dump_params(p)


@pytest.mark.parametrize("n_width", [1, 2, 50])
def test_cam_n_width_from_1_to_50_with_a_tread_width_loads(tmp_path, n_width):
    p = load_params(write(tmp_path, CONTRACT_EXAMPLE + f"    cam.n_width: {n_width}\n    tire.width: 0.205\n"))
    assert p.cam.n_width == n_width and p.tire.width == 0.205
    save_params(p, tmp_path / "out.yaml")
    assert load_params(tmp_path / "out.yaml") == p


@pytest.mark.parametrize("n_width", [0, 51, -1])
def test_cam_n_width_outside_1_to_50_is_refused_naming_the_key_and_its_range(tmp_path, n_width):
    text = CONTRACT_EXAMPLE + f"    cam.n_width: {n_width}\n    tire.width: 0.205\n"
    with pytest.raises(ParameterError, match=rf"t\.yaml: 'cam.n_width' = {n_width} is outside its range \[1, 50\]$"):
        load_params(write(tmp_path, text))


def test_a_fractional_cam_n_width_is_refused_as_not_an_integer(tmp_path):
    text = CONTRACT_EXAMPLE + "    cam.n_width: 2.5\n    tire.width: 0.205\n"
    with pytest.raises(ParameterError, match=r"'cam.n_width' must be an integer, got 2.5"):
        load_params(write(tmp_path, text))


@pytest.mark.parametrize("width", [None, "0.0"])
def test_n_width_above_1_without_a_tread_width_is_refused_with_its_reason(tmp_path, width):
    """More than one cam row needs the span they cover: 'tire.width' absent or 0 is refused,
    from a file and from with_values alike."""
    text = CONTRACT_EXAMPLE + "    cam.n_width: 10\n" + ("" if width is None else f"    tire.width: {width}\n")
    why = r"'tire.width' must be > 0 when cam.n_width > 1 \(cam.n_width = 10, tire.width = 0.0\)"
    with pytest.raises(ParameterError, match=r"^.*t\.yaml: " + why):  # names the file
        load_params(write(tmp_path, text))
    with pytest.raises(ParameterError, match="^with_values: " + why):
        load_params(write(tmp_path, CONTRACT_EXAMPLE, "ok.yaml")).with_values(**{"cam.n_width": 10})


def test_a_negative_tread_width_is_refused_naming_the_key(tmp_path):
    with pytest.raises(ParameterError, match=r"'tire.width' = -0.2 is outside its range \[0.0, 3.0\] m"):
        load_params(write(tmp_path, CONTRACT_EXAMPLE + "    tire.width: -0.2\n"))


@pytest.mark.parametrize("value", ["'abc'", ".nan", "true"])
def test_non_numeric_value_is_named(tmp_path, value):
    with pytest.raises(ParameterError, match="'tire.q_fz1'"):
        load_params(write(tmp_path, CONTRACT_EXAMPLE.replace("tire.q_fz1: 12.83", f"tire.q_fz1: {value}")))


def test_bad_choice_lists_the_choices(tmp_path):
    with pytest.raises(ParameterError, match="one of thesis, nested"):
        load_params(write(tmp_path, CONTRACT_EXAMPLE + "    softening.form: linear\n"))


def test_file_without_wildcard_section_says_so(tmp_path):
    with pytest.raises(ParameterError, match="no '/\\*\\*' section"):
        load_params(write(tmp_path, CONTRACT_EXAMPLE.replace("/**:", "tire_node:")))


def test_broken_yaml_names_the_file(tmp_path):
    f = write(tmp_path, "/**:\n  ros__parameters: [\n")
    with pytest.raises(ParameterError, match="t.yaml: not valid YAML"):
        load_params(f)


def test_failed_save_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    p = load_params(CONFIG / "tire_a.yaml")
    out = tmp_path / "tyre.yaml"
    out.write_text("old")

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(OSError):
        save_params(p, out)
    assert out.read_text() == "old"
    assert os.listdir(tmp_path) == ["tyre.yaml"]


def test_every_parameter_has_a_unit_a_description_and_a_type():
    infos = list(all_infos())
    assert len({i.key for i in infos}) == len(infos)
    for i in infos:
        assert i.spec.doc and i.spec.unit and i.type in (float, int, bool, str)
        if i.type is float:
            assert i.spec.lo is not None and i.spec.hi is not None and i.spec.lo < i.spec.hi
        if i.type is str:
            assert i.spec.choices and (i.required or i.default in i.spec.choices)


def test_written_yaml_carries_units_as_comments():
    text = dump_params(load_params(CONFIG / "tire_a.yaml"))
    assert "tire.vertical_stiffness: 202414.7  # vertical stiffness C_z0 [N/m]" in text


def test_per_load_thesis_sets_match_table_5_2():
    table = {
        ("a", 3500): (0.4320, 0.2497, 1.5183, 0.7560, 5.2885, 4.3459, 2.7453, 1.9812e5),
        ("b", 8040): (0.4375, 0.2676, 1.5611, 0.7257, 5.0409, 4.1582, 2.3514, 2.8912e5),
    }
    for (tyre, load), row in table.items():
        p = load_params(CONFIG / "thesis" / f"tire_{tyre}_{load}.yaml")
        got = (
            p.cam.a_e,
            p.cam.b_e,
            p.cam.c_e,
            p.cam.p_ls,
            p.softening.a,
            p.softening.b,
            p.softening.c,
            p.softening.d_kz,
        )
        assert np.allclose(got, row, rtol=0, atol=1e-12)


def test_saved_files_get_the_usual_permissions_not_mkstemps_private_ones(tmp_path):
    old = os.umask(0o022)
    try:
        save_params(load_params(CONFIG / "tire_a.yaml"), tmp_path / "p.yaml")
    finally:
        os.umask(old)
    assert (tmp_path / "p.yaml").stat().st_mode & 0o777 == 0o644
