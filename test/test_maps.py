"""wmr_planner.maps: Nav2 map_server YAML + images, Moving AI files, thesis scenarios.

Expected cell values are worked out by hand from nav2_map_server's map_io.cpp rules:
shade = mean of the channels / 255, occ = 1 - shade (or shade if negate), trinary: occ >
occupied_thresh -> 100, occ < free_thresh -> 0, else -1.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO_ROOT
from PIL import Image

from wmr_planner.errors import InvalidMap
from wmr_planner.grid import OCCUPIED, PlanningGrid
from wmr_planner.maps import (
    ENDPOINT_CLEARANCE,
    load_map_yaml,
    load_movingai_map,
    load_movingai_scenarios,
    parse_movingai_map,
    thesis_scenario,
)

pytestmark = pytest.mark.unit

MOVINGAI = REPO_ROOT / 'data' / 'movingai'


def write_pgm(path: Path, rows: list[list[int]], maxval: int = 255) -> None:
    """A binary (P5) PGM, written byte by byte so the test does not trust any image library."""
    height, width = len(rows), len(rows[0])
    header = f'P5\n# crafted by test_maps\n{width} {height}\n{maxval}\n'.encode()
    path.write_bytes(header + bytes(v for row in rows for v in row))


def write_yaml(path: Path, image_file: str, **overrides) -> Path:
    keys = {'image': image_file, 'resolution': 0.05, 'origin': '[-1.5, 2.0, 0.0]', 'negate': 0,
            'occupied_thresh': 0.65, 'free_thresh': 0.25}
    keys.update(overrides)
    path.write_text(''.join(f'{k}: {v}\n' for k, v in keys.items() if v is not None))
    return path


# pixel values -> occ: 0 -> 1.0, 254 -> 0.0039, 128 -> 0.498, 100 -> 0.608, 80 -> 0.686
IMAGE = [[0, 254, 128],
         [100, 80, 255]]


def test_trinary_thresholds_origin_and_vertical_flip(tmp_path: Path) -> None:
    write_pgm(tmp_path / 'map.pgm', IMAGE)
    grid = load_map_yaml(write_yaml(tmp_path / 'map.yaml', 'map.pgm'))
    assert (grid.width, grid.height, grid.resolution, grid.origin) == (3, 2, 0.05, (-1.5, 2.0))
    # image row 0 (top) is grid row 1
    np.testing.assert_array_equal(grid.data, [[-1, 100, 0],
                                              [100, 0, -1]])


def test_negate_swaps_black_and_white(tmp_path: Path) -> None:
    write_pgm(tmp_path / 'map.pgm', IMAGE)
    grid = load_map_yaml(write_yaml(tmp_path / 'map.yaml', 'map.pgm', negate=1))
    # occ = shade: 0 -> 0, 254 -> 0.996, 128 -> 0.502, 100 -> 0.392, 80 -> 0.314, 255 -> 1
    np.testing.assert_array_equal(grid.data, [[-1, -1, 100],
                                              [0, 100, -1]])


def test_thresholds_are_strict(tmp_path: Path) -> None:
    # 102 -> occ 0.6 exactly-ish; thresholds placed either side of it
    write_pgm(tmp_path / 'map.pgm', [[102]])
    assert load_map_yaml(write_yaml(tmp_path / 'a.yaml', 'map.pgm', occupied_thresh=0.59,
                                    free_thresh=0.1)).data[0, 0] == 100
    assert load_map_yaml(write_yaml(tmp_path / 'b.yaml', 'map.pgm', occupied_thresh=0.9,
                                    free_thresh=0.61)).data[0, 0] == 0
    assert load_map_yaml(write_yaml(tmp_path / 'c.yaml', 'map.pgm', occupied_thresh=0.61,
                                    free_thresh=0.59)).data[0, 0] == -1


def test_scale_mode_maps_between_thresholds_linearly(tmp_path: Path) -> None:
    # 140 -> occ 0.45098 -> (0.45098 - 0.25) / 0.4 * 100 = 50.2 -> 50; 200 -> occ 0.2157 -> 0
    # 51 -> occ 0.8 -> 100; 191 -> occ 0.25098 -> 0.245 -> 0 (just above free_thresh)
    write_pgm(tmp_path / 'map.pgm', [[140, 200, 51, 191]])
    grid = load_map_yaml(write_yaml(tmp_path / 'map.yaml', 'map.pgm', mode='scale'))
    np.testing.assert_array_equal(grid.data, [[50, 0, 100, 0]])


def test_scale_mode_transparent_pixels_are_unknown(tmp_path: Path) -> None:
    rgba = np.array([[[140, 140, 140, 255], [140, 140, 140, 254], [0, 0, 0, 0]]], dtype=np.uint8)
    Image.fromarray(rgba, 'RGBA').save(tmp_path / 'map.png')
    grid = load_map_yaml(write_yaml(tmp_path / 'map.yaml', 'map.png', mode='scale'))
    np.testing.assert_array_equal(grid.data, [[50, -1, -1]])


def test_trinary_mode_averages_alpha_with_the_colour(tmp_path: Path) -> None:
    # white opaque: shade 1 -> 0; white transparent: shade (3 * 255 + 0) / 4 / 255 = 0.75,
    # occ 0.25, not below free_thresh 0.25 -> unknown; black transparent: shade 0, occ 1 -> 100
    rgba = np.array([[[255, 255, 255, 255], [255, 255, 255, 0], [0, 0, 0, 0]]], dtype=np.uint8)
    Image.fromarray(rgba, 'RGBA').save(tmp_path / 'map.png')
    grid = load_map_yaml(write_yaml(tmp_path / 'map.yaml', 'map.png'))
    np.testing.assert_array_equal(grid.data, [[0, -1, 100]])


def test_colour_pixels_use_the_mean_of_rgb(tmp_path: Path) -> None:
    # (255, 0, 0): shade 1/3, occ 0.667 > 0.65 -> 100; (255, 255, 0): shade 2/3, occ 0.333 -> -1
    rgb = np.array([[[255, 0, 0], [255, 255, 0], [250, 255, 255]]], dtype=np.uint8)
    Image.fromarray(rgb, 'RGB').save(tmp_path / 'map.png')
    grid = load_map_yaml(write_yaml(tmp_path / 'map.yaml', 'map.png'))
    np.testing.assert_array_equal(grid.data, [[100, -1, 0]])


def test_raw_mode_copies_values_and_ignores_negate(tmp_path: Path) -> None:
    write_pgm(tmp_path / 'map.pgm', [[0, 37, 100, 101, 255]])
    for negate in (0, 1):
        grid = load_map_yaml(write_yaml(tmp_path / f'{negate}.yaml', 'map.pgm', mode='raw',
                                        negate=negate))
        np.testing.assert_array_equal(grid.data, [[0, 37, 100, -1, -1]])


def test_image_path_is_relative_to_the_yaml_file(tmp_path: Path, monkeypatch) -> None:
    (tmp_path / 'maps').mkdir()
    write_pgm(tmp_path / 'maps' / 'map.pgm', [[0]])
    yaml_path = write_yaml(tmp_path / 'maps' / 'map.yaml', 'map.pgm')
    monkeypatch.chdir(tmp_path)
    assert load_map_yaml(yaml_path).data[0, 0] == OCCUPIED
    absolute = write_yaml(tmp_path / 'abs.yaml', str(tmp_path / 'maps' / 'map.pgm'))
    assert load_map_yaml(absolute).data[0, 0] == OCCUPIED


def test_sixteen_bit_pgm(tmp_path: Path) -> None:
    height, width = 1, 2
    header = f'P5\n{width} {height}\n65535\n'.encode()
    (tmp_path / 'map.pgm').write_bytes(header + (0).to_bytes(2, 'big') + (65535).to_bytes(2, 'big'))
    grid = load_map_yaml(write_yaml(tmp_path / 'map.yaml', 'map.pgm'))
    np.testing.assert_array_equal(grid.data, [[100, 0]])


@pytest.mark.parametrize('overrides,match', [
    ({'resolution': None}, r"has no 'resolution' key"),
    ({'image': None}, r"has no 'image' key"),
    ({'origin': '[0.0, 0.0]'}, r"'origin' must be \[x, y, yaw\]"),
    ({'origin': '[0.0, 0.0, 0.5]'}, r'rotated maps are not supported'),
    ({'origin': '[.nan, 0.0, 0.0]'}, r"'origin' must be finite"),
    ({'resolution': 'fine'}, r"'resolution' must be a float"),
    ({'free_thresh': 0.7}, r'need 0 <= free_thresh < occupied_thresh <= 1'),
    ({'mode': 'fancy'}, r'map mode must be one of trinary, scale, raw'),
    ({'negate': 'maybe'}, r"'negate' must be a bool"),
    ({'image': 'missing.pgm'}, r"map image '.*missing.pgm' does not exist"),
])
def test_bad_yaml_is_an_invalid_map_with_a_reason(tmp_path: Path, overrides, match) -> None:
    write_pgm(tmp_path / 'map.pgm', [[0]])
    with pytest.raises(InvalidMap, match=match):
        load_map_yaml(write_yaml(tmp_path / 'map.yaml', 'map.pgm', **overrides))


def test_unreadable_files_are_invalid_maps(tmp_path: Path) -> None:
    with pytest.raises(InvalidMap, match='does not exist'):
        load_map_yaml(tmp_path / 'nope.yaml')
    (tmp_path / 'broken.yaml').write_text('image: [unclosed\n')
    with pytest.raises(InvalidMap, match='could not be read'):
        load_map_yaml(tmp_path / 'broken.yaml')
    (tmp_path / 'garbage.pgm').write_bytes(b'not an image')
    with pytest.raises(InvalidMap, match='could not be read'):
        load_map_yaml(write_yaml(tmp_path / 'map.yaml', 'garbage.pgm'))


def test_files_that_are_not_bounded_regular_files_are_refused(tmp_path: Path) -> None:
    """Issue 16 D6: map_yaml /dev/zero read until memory ran out. Devices, FIFOs, directories
    and files larger than their kind can be are refused from their metadata, unread."""
    import os

    fifo = tmp_path / 'fifo.yaml'
    os.mkfifo(fifo)  # opening it for reading would wait for a writer
    for path in ('/dev/zero', fifo, tmp_path):
        with pytest.raises(InvalidMap, match='is not a regular file'):
            load_map_yaml(path)
        with pytest.raises(InvalidMap, match='is not a regular file'):
            load_movingai_map(path)
    (tmp_path / 'huge.yaml').write_bytes(b'#' * (2 << 20))
    with pytest.raises(InvalidMap, match=r'has 2097152 bytes, more than the 1048576'):
        load_map_yaml(tmp_path / 'huge.yaml')
    with pytest.raises(InvalidMap, match="map image '/dev/zero' is not a regular file"):
        load_map_yaml(write_yaml(tmp_path / 'zero.yaml', '/dev/zero'))
    # an image file far larger than any image of max_cells pixels can be
    write_pgm(tmp_path / 'padded.pgm', [[0, 0], [0, 0]])
    with open(tmp_path / 'padded.pgm', 'ab') as padded:
        padded.write(b'\0' * (2 << 20))
    with pytest.raises(InvalidMap, match='more than the 1048608 a map image may have'):
        load_map_yaml(write_yaml(tmp_path / 'padded.yaml', 'padded.pgm'), max_cells=4)


def test_image_headers_that_lie_are_refused(tmp_path: Path) -> None:
    (tmp_path / 'short.pgm').write_bytes(b'P5\n100 100\n255\n' + bytes(10))  # 10 of 10000
    with pytest.raises(InvalidMap, match="map image '.*short.pgm' could not be read"):
        load_map_yaml(write_yaml(tmp_path / 'short.yaml', 'short.pgm'))
    (tmp_path / 'negative.pgm').write_bytes(b'P5\n-4 3\n255\n' + bytes(12))
    with pytest.raises(InvalidMap, match='could not be read'):
        load_map_yaml(write_yaml(tmp_path / 'negative.yaml', 'negative.pgm'))
    png = tmp_path / 'cut.png'
    noise = np.random.default_rng(3).integers(0, 256, (40, 40), dtype=np.uint8)
    Image.fromarray(noise).save(png)  # noise: the pixel data does not compress away
    png.write_bytes(png.read_bytes()[:200])  # the header promises 40 x 40, the data stops
    with pytest.raises(InvalidMap, match='could not be read'):
        load_map_yaml(write_yaml(tmp_path / 'cut.yaml', 'cut.png'))


@pytest.mark.parametrize('mode', ['L', 'LA', 'RGB', 'RGBA', 'P', 'I;16', 'grey RGB', 'grey RGBA',
                                  '1'])
@pytest.mark.parametrize('rule', [dict(), dict(negate=1), dict(mode='scale'),
                                  dict(mode='raw'), dict(mode='scale', negate=1)])
def test_every_image_mode_decodes_as_the_float_rule(tmp_path: Path, mode: str, rule) -> None:
    """The loader's lookup tables and row bands give, pixel for pixel, the float rule of
    image_to_occupancy applied to the whole image (nav2_map_server's rule, tested above)."""
    from wmr_planner.maps import _read_image, image_to_occupancy

    rng = np.random.default_rng(len(mode) + 7 * len(rule))
    shape = (37, 23)
    if mode.startswith('grey'):
        grey = rng.integers(0, 256, shape, dtype=np.uint8)
        channels = [grey] * 3 + ([rng.integers(0, 256, shape, dtype=np.uint8)]
                                 if mode.endswith('RGBA') else [])
        image = Image.fromarray(np.stack(channels, axis=2))
    elif mode == 'I;16':
        image = Image.fromarray(rng.integers(0, 65536, shape, dtype=np.uint16))
    elif mode == 'P':
        image = Image.fromarray(rng.integers(0, 256, shape + (3,), dtype=np.uint8)).convert('P')
    elif mode == '1':
        image = Image.fromarray(rng.integers(0, 2, shape, dtype=np.uint8) * 255).convert('1')
    else:
        depth = {'L': (), 'LA': (2,), 'RGB': (3,), 'RGBA': (4,)}[mode]
        image = Image.fromarray(rng.integers(0, 256, shape + depth, dtype=np.uint8))
        assert image.mode == mode
    image.save(tmp_path / 'map.png')
    yaml_path = write_yaml(tmp_path / 'map.yaml', 'map.png', **rule)
    expected = image_to_occupancy(_read_image(tmp_path / 'map.png'), rule.get('mode', 'trinary'),
                                  bool(rule.get('negate', 0)), 0.65, 0.25)
    np.testing.assert_array_equal(load_map_yaml(yaml_path).data, expected)


def test_images_over_max_cells_are_refused_before_decoding(tmp_path: Path) -> None:
    (tmp_path / 'big.pgm').write_bytes(b'P5\n3000 2000\n255\n')  # 6e6 pixels announced, none sent
    yaml_path = write_yaml(tmp_path / 'big.yaml', 'big.pgm')
    with pytest.raises(InvalidMap, match=r'3000 x 2000 = 6000000 cells exceeds max_cells=1000000'):
        load_map_yaml(yaml_path, max_cells=1_000_000)
    with pytest.raises(InvalidMap, match='could not be read'):
        load_map_yaml(yaml_path)  # no limit: decoding finds the file truncated
    (tmp_path / 'bomb.pgm').write_bytes(b'P5\n30000 20000\n255\n')  # over PIL's bomb limit
    with pytest.raises(InvalidMap, match='could not be read: .*decompression bomb'):
        load_map_yaml(write_yaml(tmp_path / 'bomb.yaml', 'bomb.pgm'))
    write_pgm(tmp_path / 'map.pgm', IMAGE)
    assert load_map_yaml(write_yaml(tmp_path / 'map.yaml', 'map.pgm'), max_cells=6).width == 3


def test_scale_mode_with_negate(tmp_path: Path) -> None:
    # negate: occ = shade; 140 -> 0.549 -> (0.549 - 0.25) / 0.4 * 100 = 74.75 -> 75;
    # 51 -> 0.2 -> 0; 200 -> 0.784 -> 100
    write_pgm(tmp_path / 'map.pgm', [[140, 51, 200]])
    grid = load_map_yaml(write_yaml(tmp_path / 'map.yaml', 'map.pgm', mode='scale', negate=1))
    np.testing.assert_array_equal(grid.data, [[75, 0, 100]])


def test_movingai_map_rows_are_flipped() -> None:
    text = 'type octile\nheight 2\nwidth 3\nmap\n@..\n.GT\n'
    grid = parse_movingai_map(text)
    # (0, 0) is top-left in Moving AI, so '@' is grid cell (ix 0, iy 1)
    np.testing.assert_array_equal(grid.data, [[0, 0, 100],
                                              [100, 0, 0]])
    assert grid.resolution == 1.0 and grid.origin == (0.0, 0.0)


@pytest.mark.parametrize('text,match', [
    ('type octile\nheight 1\nwidth 2\nmap\n.S\n', r"unsupported terrain \['S'\]"),
    ('type octile\nheight 2\nwidth 2\nmap\n..\n', 'expected 2 rows of 2 characters'),
    ('type octile\nheight x\nwidth 2\nmap\n..\n', "integer 'height' and 'width'"),
    ('type octile\nheight 1\nwidth 2\n', "no 'map' line"),
])
def test_bad_movingai_maps(text: str, match: str) -> None:
    with pytest.raises(InvalidMap, match=match):
        parse_movingai_map(text)


def test_movingai_sample_files() -> None:
    grid = load_movingai_map(MOVINGAI / 'random-32-32-20.map')
    scenarios = load_movingai_scenarios(MOVINGAI / 'random-32-32-20-random-1.scen')
    assert (grid.width, grid.height) == (32, 32)
    assert len(scenarios) == 409
    first = scenarios[0]  # "7  random-32-32-20.map  32 32  5 16  31 24  31.31370850"
    assert (first.bucket, first.map_name) == (7, 'random-32-32-20.map')
    assert first.start == (5, 31 - 16) and first.goal == (31, 31 - 24)
    assert first.optimal_length == pytest.approx(31.3137085)
    lines = (MOVINGAI / 'random-32-32-20.map').read_text().splitlines()[4:]
    blocked = sum(row.count('@') + row.count('T') + row.count('O') for row in lines)
    assert int((grid.data == OCCUPIED).sum()) == blocked
    assert lines[0][10] == '@' and grid.data[31, 10] == OCCUPIED


def test_scenario_lines_without_nine_fields_are_skipped(tmp_path: Path) -> None:
    path = tmp_path / 'x.scen'
    path.write_text('version 1\n0\tm.map\t4\t4\t0\t0\t3\t3\t4.24264069\nshort\tline\n')
    scenarios = load_movingai_scenarios(path)
    assert len(scenarios) == 1 and scenarios[0].goal == (3, 0)


def test_thesis_scenario_geometry() -> None:
    scenario = thesis_scenario(5, 1)
    grid = scenario.occupancy
    assert (grid.width, grid.height, grid.resolution, grid.origin) == (20, 20, 1.0, (0.5, 0.5))
    # thesis coordinates are cell centres: cell (i, j) is at (i + 1, j + 1) m
    assert grid.cell_to_world((0, 0)) == (1.0, 1.0) and grid.cell_to_world((19, 19)) == (20.0, 20.0)
    assert scenario.start == (1.0, 1.0) and scenario.goal == (20.0, 20.0)
    assert len(scenario.circles) == 5


@pytest.mark.parametrize('obstacles', range(0, 11))
def test_thesis_scenarios_never_cover_start_or_goal(obstacles: int) -> None:
    for seed in range(1, 11):
        scenario = thesis_scenario(obstacles, seed)
        grid = PlanningGrid(scenario.occupancy, robot_radius=0.4)
        assert grid.is_free((0, 0)) and grid.is_free((19, 19))
        assert grid.connected((0, 0), (19, 19))
        for cx, cy, radius in scenario.circles:
            assert 1.0 <= radius <= 2.5
            assert float(cx).is_integer() and float(cy).is_integer()  # centred on grid points
            for x, y in (scenario.start, scenario.goal):
                assert math.dist((cx, cy), (x, y)) >= radius + ENDPOINT_CLEARANCE
        # a cell is occupied exactly when its centre is inside some circle
        ys, xs = np.mgrid[1:21, 1:21]
        inside = np.zeros((20, 20), dtype=bool)
        for cx, cy, radius in scenario.circles:
            inside |= np.hypot(xs - cx, ys - cy) <= radius
        np.testing.assert_array_equal(scenario.occupancy.data == OCCUPIED, inside)


def test_thesis_scenarios_are_seeded() -> None:
    a, b, c = thesis_scenario(6, 3), thesis_scenario(6, 3), thesis_scenario(6, 4)
    assert a.circles == b.circles
    np.testing.assert_array_equal(a.occupancy.data, b.occupancy.data)
    assert a.circles != c.circles


def test_default_mission_scenario_is_not_trivial() -> None:
    """5 obstacles, seed 1 (the mission's default) puts an obstacle on the start-goal diagonal."""
    data = thesis_scenario(5, 1).occupancy.data
    assert any(data[k, k] == OCCUPIED for k in range(20))
