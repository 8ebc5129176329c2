"""Bad OpenCRG input: one error class (CrgError, a ValueError), a one-line message naming the
file, nothing half-done (a writer leaves no file behind)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from tire_enveloping.io.crg import load_crg
from tire_enveloping.io.crg_write import write_crg, write_profile_crg
from tire_enveloping.io.errors import CrgError
from tire_enveloping.model import trapezoidal_cleat

DATA = Path(__file__).resolve().parents[1] / 'data' / 'opencrg'
STRAIGHT = DATA / 'crg-txt' / 'handmade_straight.crg'


def refused(path: Path | str, **kw: object) -> str:
    with pytest.raises(CrgError) as info:
        load_crg(path, **kw)  # type: ignore[arg-type]
    msg = str(info.value)
    assert '\n' not in msg and msg.startswith(f'{path}: '), msg
    assert isinstance(info.value, ValueError) and info.value.path == Path(path)
    return msg


def test_a_missing_file_is_refused(tmp_path: Path) -> None:
    assert refused(tmp_path / 'nowhere.crg').endswith('no such file')


def test_a_directory_is_refused(tmp_path: Path) -> None:
    assert 'is a directory' in refused(tmp_path)


@pytest.mark.parametrize(
    'content',
    [
        b'',
        b'hello world\n$$$$\n1 2 3\n',
        os.urandom(4096),
        STRAIGHT.read_bytes()[:3000],
        (DATA / 'crg-bin' / 'belgian_block.crg').read_bytes()[:700_000],
    ],
    ids=['empty', 'text', 'random-bytes', 'truncated-text', 'truncated-binary'],
)
def test_a_file_that_does_not_parse_is_refused(tmp_path: Path, content: bytes) -> None:
    bad = tmp_path / 'bad.crg'
    bad.write_bytes(content)
    assert 'not a readable OpenCRG file' in refused(bad)


def test_the_sample_referencing_a_missing_file_is_refused() -> None:
    msg = refused(DATA / 'crg-txt' / 'testOptionBorderMode.crg')
    assert 'references ../../../crg-txt/handmade_sloped_opt.crg, which does not exist' in msg


def test_a_reference_to_a_missing_file_is_refused(tmp_path: Path) -> None:
    ref = tmp_path / 'ref.crg'
    ref.write_text('$ROAD_CRG_FILE\n  data/gone.crg\n$\n')
    assert 'references data/gone.crg, which does not exist' in refused(ref)
    (tmp_path / 'data').mkdir()
    (tmp_path / 'data' / 'gone.crg').write_bytes(STRAIGHT.read_bytes())
    assert load_crg(ref).u_range == (0.0, 22.0)  # the same file loads once it is there


def test_heights_beyond_a_kilometre_are_refused(tmp_path: Path) -> None:
    z = np.zeros((5, 3))
    z[2, 1] = -1500.0
    path = write_crg(tmp_path / 'deep.crg', z, du=1.0, v=[-1.0, 0.0, 1.0])
    assert '|z| = 1500 m at u = 2 m, v = 0 m' in refused(path)
    z[2, 1] = -999.0
    assert load_crg(write_crg(tmp_path / 'ok.crg', z, du=1.0, v=[-1.0, 0.0, 1.0])).uv_height(2.0, 0.0) == -999.0


def test_heights_beyond_a_kilometre_after_the_modifiers_are_refused(tmp_path: Path) -> None:
    text = STRAIGHT.read_text()
    assert '$ROAD_CRG_MODS' not in text
    lifted = tmp_path / 'lifted.crg'
    lifted.write_text(text.replace('$ROAD_CRG ', '$ROAD_CRG_MODS\n REFLINE_OFFSET_Z = 2000.0\n$ROAD_CRG ', 1))
    assert 'after the modifiers' in refused(lifted)
    scaled = tmp_path / 'scaled.crg'
    scaled.write_text(text.replace('$ROAD_CRG ', '$ROAD_CRG_MODS\n SCALE_Z_GRID = 1.0e6\n$ROAD_CRG ', 1))
    plain = tmp_path / 'plain.crg'  # the same file without them loads
    plain.write_text(text)
    assert np.nanmax(np.abs(load_crg(plain).uv_height(np.arange(23.0), 0.0))) < 1.0
    assert 'exceeds 1000 m' in refused(scaled)


def test_absurd_border_offsets_and_unknown_options_are_refused() -> None:
    assert 'border offsets' in refused(STRAIGHT, border_offset_u=5000.0)
    assert 'border_mode_u must be one of none, ex_zero, ex_keep, repeat, reflect' in refused(
        STRAIGHT, border_mode_u='wrap'
    )
    assert 'border_offset_v must be a finite number' in refused(STRAIGHT, border_offset_v=math.nan)


def test_a_pose_where_the_border_mode_gives_no_height_gets_nan() -> None:
    road = load_crg(STRAIGHT, border_mode_u='none', border_mode_v='none')
    x, y = road.uv_to_xy(np.array([-0.5, 5.0, 5.0, 23.0]), np.array([0.0, 0.0, 1.6, 0.0]))
    z = road.height(x, y)
    assert np.isnan(z[[0, 2, 3]]).all() and np.isfinite(z[1])
    assert not road.on_road(x, y)[[0, 2, 3]].any() and road.on_road(x, y)[1]


def test_the_writer_refuses_a_profile_off_its_nodes_and_leaves_nothing(tmp_path: Path) -> None:
    cleat = trapezoidal_cleat(0.010, 0.050, 45.0)
    out = tmp_path / 'cleat.crg'
    with pytest.raises(CrgError, match=r'cleat\.crg: profile vertex x = -0\.025 m is not on a u node'):
        write_profile_crg(out, cleat, du=0.002 / 3)
    with pytest.raises(CrgError, match='cannot write this road'):
        write_crg(out, np.full((4, 2), np.inf), du=1.0, v=[-1.0, 1.0])
    assert list(tmp_path.iterdir()) == []


def test_a_failed_write_keeps_the_previous_file(tmp_path: Path) -> None:
    out = write_crg(tmp_path / 'road.crg', np.zeros((4, 2)), du=1.0, v=[-1.0, 1.0])
    before = out.read_bytes()
    with pytest.raises(CrgError):
        write_crg(out, np.zeros((1, 2)), du=1.0, v=[-1.0, 1.0])
    assert out.read_bytes() == before and len(list(tmp_path.iterdir())) == 1
