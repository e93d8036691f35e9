"""Map sources: Nav2 map_server YAML + image, Moving AI ``.map``/``.scen``, circle scenarios.

* :func:`load_map_yaml` follows nav2_map_server's ``loadMapYaml``/``loadMapFromFile``: keys
  ``image`` (relative to the YAML file), ``resolution``, ``origin`` [x, y, yaw], ``negate``,
  ``occupied_thresh``, ``free_thresh``, optional ``mode`` (trinary, default; scale; raw). A
  pixel's shade is the mean of its R, G, B channels (and, in trinary mode only, its alpha) on
  0..1; ``occ = shade if negate else 1 - shade``; trinary: ``occ > occupied_thresh`` -> 100,
  ``occ < free_thresh`` -> 0, else -1; scale: like trinary but a pixel that is not fully opaque
  is -1 and values in between map linearly to 0..100 (rounded half to even, as ``std::rint``);
  raw: ``round(shade * 255)`` if it lies in 0..100, else -1 (negate ignored). Image row 0 is
  the top of the map, grid row 0 the bottom.
* :func:`load_movingai_map` / :func:`load_movingai_scenarios` read the Moving AI grid benchmark
  (Sturtevant 2012): ``.`` and ``G`` passable, ``@ O T`` blocked; (0, 0) is the top-left.
* :func:`office_floor` generates a large office floor (rooms, walls, doors, furniture; seeded),
  the scale of real robot maps for the benchmarks.
* :func:`thesis_scenario` builds the thesis's experiment (section 4.2): a 20 x 20 grid of
  1 m cells whose centres are the thesis's integer coordinates 1..20, start (1, 1), goal
  (20, 20), N circular obstacles centred on random grid points (seeded), never covering start
  or goal.
"""

from __future__ import annotations

import io
import math
import os
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from PIL import Image

from wmr_planner.errors import InvalidMap
from wmr_planner.grid import FREE, OCCUPIED, UNKNOWN, Cell, OccupancyGrid, PlanningGrid

__all__ = [
    'MAP_MODES',
    'CircleScenario',
    'MovingAiScenario',
    'circle_scenario',
    'image_to_occupancy',
    'load_map_yaml',
    'load_movingai_map',
    'load_movingai_scenarios',
    'office_floor',
    'parse_movingai_map',
    'thesis_scenario',
    'write_map_yaml',
]

MAP_MODES = ('trinary', 'scale', 'raw')

# Thesis section 4.2: start (1, 1), goal (20, 20) on a 20 x 20 map of 1 m cells.
THESIS_START = (1.0, 1.0)  # [m]
THESIS_GOAL = (20.0, 20.0)  # [m]
THESIS_SIZE = 20  # [cells]
THESIS_RESOLUTION = 1.0  # [m/cell]
# The figures with the obstacles are missing from the text; circles of 1-2.5 m radius on the
# 20 m map (see docs/thesis-notes.md).
THESIS_RADIUS_RANGE = (1.0, 2.5)  # [m]
# Obstacle circles keep this much more than their radius from start and goal, so the start and
# goal cells and their neighbours stay free.
ENDPOINT_CLEARANCE = 1.5  # [m]
# Robot radius [m] under which thesis scenarios are guaranteed solvable.
THESIS_CHECK_RADIUS = 0.5
# [m] the planner's default robot_radius: half the ~0.5 m wheel separation plus a margin
THESIS_ROBOT_RADIUS = 0.4


# --- Nav2 map_server ----------------------------------------------------------------------

def _yaml_value(doc: dict, key: str, kind: type, source: str):
    if key not in doc:
        raise InvalidMap(f"map YAML '{source}' has no '{key}' key")
    value = doc[key]
    try:
        if kind is bool:
            if isinstance(value, str):
                raise ValueError
            return bool(int(value))
        if kind is float and isinstance(value, bool):
            raise ValueError
        return kind(value)
    except (TypeError, ValueError):
        raise InvalidMap(f"map YAML '{source}': '{key}' must be a {kind.__name__}, "
                         f'got {value!r}') from None


def image_to_occupancy(pixels: np.ndarray, mode: str = 'trinary', negate: bool = False,
                       occupied_thresh: float = 0.65, free_thresh: float = 0.25) -> np.ndarray:
    """Occupancy values (height, width) int8 of an image, rows flipped so row 0 is the bottom.

    Args:
        pixels: (rows, cols) grey or (rows, cols, channels) RGB/RGBA array, values 0..1.
        mode: 'trinary', 'scale' or 'raw' (nav2_map_server's MapMode).
        negate: white is occupied instead of free (ignored in raw mode, as in Nav2).
        occupied_thresh, free_thresh: thresholds on the occupancy probability, 0..1.
    """
    if mode not in MAP_MODES:
        raise InvalidMap(f"map mode must be one of {', '.join(MAP_MODES)}, got '{mode}'")
    pixels = np.asarray(pixels, dtype=float)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    if pixels.ndim != 3 or pixels.shape[2] not in (1, 2, 3, 4):
        raise InvalidMap(f'image must be grey, grey+alpha, RGB or RGBA, got shape {pixels.shape}')
    channels = pixels.shape[2]
    has_alpha = channels in (2, 4)
    colour = pixels[:, :, :channels - 1] if has_alpha else pixels
    colour = np.repeat(colour, 3, axis=2) if colour.shape[2] == 1 else colour
    alpha = pixels[:, :, -1] if has_alpha else np.ones(pixels.shape[:2])
    if mode == 'trinary' and has_alpha:
        shade = (colour.sum(axis=2) + alpha) / 4.0  # Nav2 averages alpha in, trinary only
    else:
        shade = colour.mean(axis=2)
    occ = shade if negate else 1.0 - shade
    if mode == 'raw':
        value = np.round(shade * 255.0)
        cells = np.where((value >= FREE) & (value <= OCCUPIED), value, UNKNOWN)
    else:
        cells = np.full(shade.shape, UNKNOWN, dtype=float)
        if mode == 'scale':
            between = np.rint((occ - free_thresh) / (occupied_thresh - free_thresh) * 100.0)
            cells = np.where((occ >= free_thresh) & (occ <= occupied_thresh), between, cells)
        cells = np.where(occ > occupied_thresh, OCCUPIED, cells)
        cells = np.where(occ < free_thresh, FREE, cells)
        if mode == 'scale':
            cells = np.where(alpha < 1.0, UNKNOWN, cells)
    return np.ascontiguousarray(cells[::-1].astype(np.int8))


# Largest files the loaders read [bytes]: a map YAML is a few lines; an image may take up to 8
# bytes per pixel (16-bit RGBA) plus its header; a Moving AI file one byte per cell plus a line
# break per row. Anything else (a device such as /dev/zero, a FIFO, a directory, or a file
# larger than its header can justify) is refused before it is read.
MAX_YAML_BYTES = 1 << 20
IMAGE_BYTES_PER_CELL = 8
MAX_TEXT_BYTES = 64 << 20


def read_bounded(path: str | os.PathLike[str], limit: int, what: str) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes.

    Raises:
        InvalidMap: the file does not exist, is not a regular file, or is larger than ``limit``.
    """
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer (it is refused below anyway)
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise InvalidMap(f"{what} '{path}' does not exist") from None
    except OSError as error:
        raise InvalidMap(f"{what} '{path}' could not be read: {error.strerror}") from None
    try:
        status = os.fstat(descriptor)
        if not stat.S_ISREG(status.st_mode):
            raise InvalidMap(f"{what} '{path}' is not a regular file")
        if status.st_size > limit:
            raise InvalidMap(f"{what} '{path}' has {status.st_size} bytes, more than the "
                             f'{limit} a {what} may have')
        with os.fdopen(descriptor, 'rb', closefd=False) as stream:
            content = stream.read(limit + 1)
    except OSError as error:
        raise InvalidMap(f"{what} '{path}' could not be read: {error}") from None
    finally:
        os.close(descriptor)
    if len(content) > limit:  # the file grew while being read
        raise InvalidMap(f"{what} '{path}' has more than the {limit} bytes a {what} may have")
    return content


def _decode_image(path: Path, max_cells: int | None) -> Image.Image:
    """The image of a bounded regular file, its size checked against ``max_cells`` from the
    header before any pixel is decoded (so a huge or lying map file cannot exhaust memory)."""
    from PIL import Image, UnidentifiedImageError

    limit = IMAGE_BYTES_PER_CELL * (max_cells if max_cells is not None else 1 << 27) + (1 << 20)
    content = read_bounded(path, limit, 'map image')
    try:
        image = Image.open(io.BytesIO(content))
        width, height = image.size
        if max_cells is not None and width * height > max_cells:
            raise InvalidMap(f"map image '{path}' of {width} x {height} = {width * height} "
                             f'cells exceeds max_cells={max_cells}')
        image.load()
        return image
    except (UnidentifiedImageError, Image.DecompressionBombError, OSError, ValueError,
            SyntaxError) as error:
        raise InvalidMap(f"map image '{path}' could not be read: {error}") from None


def _read_image(path: Path, max_cells: int | None = None) -> np.ndarray:
    """Pixels of an image file on 0..1: (rows, cols) or (rows, cols, channels)."""
    image = _decode_image(path, max_cells)
    return _pixels(image)


def _pixels(image) -> np.ndarray:
    if image.mode in ('I;16', 'I;16B', 'I;16L', 'I'):
        return np.asarray(image, dtype=float) / 65535.0
    if image.mode in ('1', 'L', 'LA', 'RGB', 'RGBA'):
        converted = image.convert('L') if image.mode == '1' else image
    elif image.mode == 'P':
        converted = image.convert('RGBA' if 'transparency' in image.info else 'RGB')
    else:
        converted = image.convert('RGBA' if 'A' in image.mode else 'RGB')
    return np.asarray(converted, dtype=float) / 255.0


def image_file_to_occupancy(path: Path, max_cells: int | None, mode: str, negate: bool,
                            occupied_thresh: float, free_thresh: float) -> np.ndarray:
    """:func:`image_to_occupancy` of an image file, without its pixels as floats.

    A pixel's value depends only on its channel values, so for 8- and 16-bit images the rule is
    evaluated once per possible value (by :func:`image_to_occupancy` itself, so the result is
    the same to the last bit) and looked up; other images go through it in bands of rows. Either
    way the memory is a few bytes per pixel, not the 24 to 32 of float pixels."""
    image = _decode_image(path, max_cells)
    rule = (mode, negate, occupied_thresh, free_thresh)
    if image.mode == '1':
        image = image.convert('L')
    elif image.mode == 'P':
        image = image.convert('RGBA' if 'transparency' in image.info else 'RGB')
    elif image.mode not in ('L', 'LA', 'RGB', 'RGBA', 'I;16', 'I;16B', 'I;16L', 'I'):
        image = image.convert('RGBA' if 'A' in image.mode else 'RGB')
    if image.mode in ('L', 'I;16', 'I;16B', 'I;16L'):
        levels, scale = (256, 255.0) if image.mode == 'L' else (65536, 65535.0)
        values = np.asarray(image)
        table = image_to_occupancy((np.arange(levels) / scale)[None, :], *rule)[0]
        return np.ascontiguousarray(table[values.astype(np.int64)][::-1])
    pairs = None  # (grey, alpha) per pixel when the image is grey with an alpha channel
    if image.mode == 'LA':
        pairs = np.asarray(image)
    elif image.mode in ('RGB', 'RGBA'):
        channels = np.asarray(image)
        grey = (channels[:, :, 0] == channels[:, :, 1]).all() and \
            (channels[:, :, 1] == channels[:, :, 2]).all()
        if grey and image.mode == 'RGB':  # the same per-pixel rule as a grey image
            table = image_to_occupancy((np.arange(256) / 255.0)[None, :], *rule)[0]
            return np.ascontiguousarray(table[channels[:, :, 0]][::-1])
        if grey:
            pairs = channels[:, :, [0, 3]]
    if pairs is not None:  # one value per (grey, alpha) pair
        levels = np.arange(256) / 255.0
        table = image_to_occupancy(np.stack(np.meshgrid(levels, levels, indexing='ij'), axis=2),
                                   *rule)[::-1]  # undo the row flip: table[grey, alpha]
        return np.ascontiguousarray(table[pairs[:, :, 0], pairs[:, :, 1]][::-1])
    pixels = _pixels(image) if image.mode == 'I' else np.asarray(image)
    scale = 1.0 if image.mode == 'I' else 255.0
    rows = []
    for top in range(0, pixels.shape[0], 256):  # bands of rows: bounded float temporaries
        rows.append(image_to_occupancy(pixels[top:top + 256] / scale, *rule))
    return np.ascontiguousarray(np.concatenate(rows[::-1], axis=0))


def load_map_yaml(path: str | os.PathLike[str], max_cells: int | None = None) -> OccupancyGrid:
    """Load a Nav2 map_server map (YAML + PGM/PNG/...) as an :class:`OccupancyGrid`.

    Raises:
        InvalidMap: missing or malformed keys, unreadable image, rotated origin, an image of
            more than ``max_cells`` pixels (None = no limit).
    """
    path = Path(path)
    content = read_bounded(path, MAX_YAML_BYTES, 'map YAML')
    try:
        doc = yaml.safe_load(content.decode('utf-8'))
    except (UnicodeDecodeError, yaml.YAMLError, RecursionError) as error:
        raise InvalidMap(f"map YAML '{path}' could not be read: {error}") from None
    if not isinstance(doc, dict):
        raise InvalidMap(f"map YAML '{path}' is not a mapping of keys")
    image = _yaml_value(doc, 'image', str, str(path))
    if not image:
        raise InvalidMap(f"map YAML '{path}': the image tag is empty")
    resolution = _yaml_value(doc, 'resolution', float, str(path))
    origin = doc.get('origin')
    if origin is None:
        raise InvalidMap(f"map YAML '{path}' has no 'origin' key")
    if not isinstance(origin, (list, tuple)) or len(origin) != 3:
        raise InvalidMap(f"map YAML '{path}': 'origin' must be [x, y, yaw], got {origin!r}")
    try:
        origin = [float(v) for v in origin]
    except (TypeError, ValueError):
        raise InvalidMap(f"map YAML '{path}': 'origin' must be numbers, got {origin!r}") from None
    if not all(math.isfinite(v) for v in origin):
        raise InvalidMap(f"map YAML '{path}': 'origin' must be finite, got {origin!r}")
    if abs(origin[2]) > 1e-12:
        raise InvalidMap(f"map YAML '{path}': rotated maps are not supported "
                         f'(origin yaw {origin[2]} rad, must be 0)')
    free_thresh = _yaml_value(doc, 'free_thresh', float, str(path))
    occupied_thresh = _yaml_value(doc, 'occupied_thresh', float, str(path))
    if not 0.0 <= free_thresh < occupied_thresh <= 1.0:
        raise InvalidMap(f"map YAML '{path}': need 0 <= free_thresh < occupied_thresh <= 1, "
                         f'got {free_thresh} and {occupied_thresh}')
    negate = _yaml_value(doc, 'negate', bool, str(path))
    mode = str(doc.get('mode', 'trinary'))
    image_path = Path(image) if os.path.isabs(image) else path.parent / image
    if mode not in MAP_MODES:
        raise InvalidMap(f"map mode must be one of {', '.join(MAP_MODES)}, got '{mode}'")
    cells = image_file_to_occupancy(image_path, max_cells, mode, negate, occupied_thresh,
                                    free_thresh)
    return OccupancyGrid(cells, resolution, (origin[0], origin[1]))


def write_map_yaml(occupancy: OccupancyGrid, path: str | os.PathLike[str]) -> Path:
    """Save a map as nav2_map_saver does in trinary mode: ``<name>.pgm`` beside the YAML,
    free 254, occupied 0, unknown 205, thresholds 0.65 and 0.25 (so loading it gives back the
    same cells: 100 for any value >= 65, 0 below 65, -1 unknown). Returns the YAML path."""
    path = Path(path)
    image = path.with_suffix('.pgm')
    data = occupancy.data
    pixels = np.where(data == UNKNOWN, 205, np.where(data >= 65, 0, 254)).astype(np.uint8)
    header = f'P5\n{occupancy.width} {occupancy.height}\n255\n'.encode()
    image.write_bytes(header + np.ascontiguousarray(pixels[::-1]).tobytes())
    ox, oy = occupancy.origin
    path.write_text(f'image: {image.name}\nmode: trinary\nresolution: {occupancy.resolution}\n'
                    f'origin: [{ox}, {oy}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n'
                    'free_thresh: 0.25\n')
    return path


# --- Moving AI ------------------------------------------------------------------------------

_MOVINGAI_PASSABLE = frozenset('.G')
_MOVINGAI_BLOCKED = frozenset('@OT')


@dataclass(frozen=True)
class MovingAiScenario:
    """One line of a Moving AI ``.scen`` file, cells in grid convention (row 0 at the bottom)."""

    bucket: int
    map_name: str
    start: Cell  # (ix, iy)
    goal: Cell  # (ix, iy)
    optimal_length: float  # [cells] diagonal sqrt(2), no corner cutting


def parse_movingai_map(text: str, source: str = '<string>') -> OccupancyGrid:
    """An :class:`OccupancyGrid` (1 m cells, origin (0, 0)) from ``.map`` text."""
    lines = text.splitlines()
    header: dict[str, str] = {}
    row = 0
    while row < len(lines) and lines[row].strip().lower() != 'map':
        parts = lines[row].split()
        if len(parts) == 2:
            header[parts[0].lower()] = parts[1]
        elif parts:
            raise InvalidMap(f"Moving AI map '{source}': bad header line {row + 1}: {lines[row]!r}")
        row += 1
    if row == len(lines):
        raise InvalidMap(f"Moving AI map '{source}': no 'map' line")
    try:
        height, width = int(header['height']), int(header['width'])
    except (KeyError, ValueError):
        raise InvalidMap(f"Moving AI map '{source}': header needs integer 'height' and 'width'") \
            from None
    if header.get('type', 'octile') != 'octile':
        raise InvalidMap(f"Moving AI map '{source}': type must be octile, got {header['type']!r}")
    body = [line.rstrip('\r\n') for line in lines[row + 1:row + 1 + height]]
    if len(body) != height or any(len(line) != width for line in body) or width <= 0:
        raise InvalidMap(f"Moving AI map '{source}': expected {height} rows of {width} characters")
    symbols = set(''.join(body))
    unknown = symbols - _MOVINGAI_PASSABLE - _MOVINGAI_BLOCKED
    if unknown:
        raise InvalidMap(f"Moving AI map '{source}': unsupported terrain {sorted(unknown)} "
                         '(only . G passable and @ O T blocked are supported)')
    top_down = np.array([[OCCUPIED if c in _MOVINGAI_BLOCKED else FREE for c in line]
                         for line in body], dtype=np.int8)
    return OccupancyGrid(top_down[::-1], 1.0, (0.0, 0.0))


def _read_text(path: str | os.PathLike[str], what: str) -> str:
    try:
        return read_bounded(path, MAX_TEXT_BYTES, what).decode('utf-8')
    except UnicodeDecodeError as error:
        raise InvalidMap(f"{what} '{path}' could not be read: {error}") from None


def load_movingai_map(path: str | os.PathLike[str]) -> OccupancyGrid:
    return parse_movingai_map(_read_text(path, 'Moving AI map'), str(path))


def load_movingai_scenarios(path: str | os.PathLike[str]) -> list[MovingAiScenario]:
    """Every scenario of a ``.scen`` file; lines without 9 tab-separated fields are skipped."""
    lines = _read_text(path, 'Moving AI scenarios').splitlines()
    scenarios = []
    for number, line in enumerate(lines, start=1):
        fields = line.split('\t')
        if len(fields) != 9:
            continue
        try:
            bucket, height = int(fields[0]), int(fields[3])
            sx, sy, gx, gy = (int(v) for v in fields[4:8])
            optimal = float(fields[8])
        except ValueError:
            raise InvalidMap(f"Moving AI scenarios '{path}' line {number}: bad numbers") from None
        scenarios.append(MovingAiScenario(bucket, fields[1], (sx, height - 1 - sy),
                                          (gx, height - 1 - gy), optimal))
    return scenarios


# --- Circle scenarios (the thesis's experiment) ------------------------------------------

@dataclass(frozen=True, eq=False)
class CircleScenario:
    """A map of circular obstacles with its start and goal."""

    occupancy: OccupancyGrid
    start: tuple[float, float]  # [m] map frame
    goal: tuple[float, float]  # [m] map frame
    circles: tuple[tuple[float, float, float], ...]  # (x, y, radius) [m]


def rasterise_circles(width: int, height: int, resolution: float, origin: tuple[float, float],
                      circles) -> np.ndarray:
    """Occupancy (height, width): a cell is occupied when its centre lies inside a circle."""
    xs = origin[0] + (np.arange(width) + 0.5) * resolution
    ys = origin[1] + (np.arange(height) + 0.5) * resolution
    x, y = np.meshgrid(xs, ys)
    data = np.full((height, width), FREE, dtype=np.int8)
    for cx, cy, radius in circles:
        data[np.hypot(x - cx, y - cy) <= radius] = OCCUPIED
    return data


def circle_scenario(width: int, height: int, obstacles: int, seed: int, *,
                    start: tuple[float, float], goal: tuple[float, float],
                    radius_range: tuple[float, float], resolution: float = 1.0,
                    origin: tuple[float, float] = (0.0, 0.0), robot_radius: float = 0.0,
                    require_path: bool = True, max_attempts: int = 1000) -> CircleScenario:
    """Random circles: centres at cell centres drawn uniformly, radii uniform in ``radius_range``.

    No circle comes within its radius + ``ENDPOINT_CLEARANCE`` of start or goal. With
    ``require_path``, obstacle sets that disconnect start from goal (on the grid inflated by
    ``robot_radius``) are drawn again from the same random stream, so a seed names one map.
    """
    if obstacles < 0:
        raise ValueError(f'obstacles must be >= 0, got {obstacles}')
    low, high = radius_range
    if not 0.0 < low <= high:
        raise ValueError(f'radius_range must satisfy 0 < low <= high, got {radius_range}')
    rng = np.random.default_rng(seed)
    for _attempt in range(max_attempts):
        circles = []
        while len(circles) < obstacles:
            ix, iy = rng.integers(0, width), rng.integers(0, height)
            cx, cy = origin[0] + (ix + 0.5) * resolution, origin[1] + (iy + 0.5) * resolution
            radius = rng.uniform(low, high)
            if min(math.dist((cx, cy), start), math.dist((cx, cy), goal)) \
                    < radius + ENDPOINT_CLEARANCE:
                continue
            circles.append((float(cx), float(cy), float(radius)))
        data = rasterise_circles(width, height, resolution, origin, circles)
        occupancy = OccupancyGrid(data, resolution, origin)
        scenario = CircleScenario(occupancy, start, goal, tuple(circles))
        if not require_path:
            return scenario
        grid = PlanningGrid(occupancy, robot_radius)
        a, b = grid.world_to_cell(*start), grid.world_to_cell(*goal)
        if grid.is_free(a) and grid.is_free(b) and grid.connected(a, b):
            return scenario
    raise RuntimeError(f'no connected map with {obstacles} circles after {max_attempts} draws')


def thesis_scenario(obstacles: int = 5, seed: int = 1, *,
                    radius_range: tuple[float, float] = THESIS_RADIUS_RANGE) -> CircleScenario:
    """The thesis's map: 20 x 20 cells of 1 m, cell (i, j) centred at (i + 1, j + 1) m.

    The origin is (0.5, 0.5) m so the thesis's integer coordinates are cell centres; start
    (1, 1) is cell (0, 0), goal (20, 20) is cell (19, 19). The map depends only on
    ``obstacles`` and ``seed``: it is redrawn until start and goal connect for any robot
    radius up to half a cell (THESIS_CHECK_RADIUS), which on 1 m cells inflates nothing.
    """
    return circle_scenario(THESIS_SIZE, THESIS_SIZE, obstacles, seed,
                           start=THESIS_START, goal=THESIS_GOAL, radius_range=radius_range,
                           resolution=THESIS_RESOLUTION, origin=(0.5, 0.5),
                           robot_radius=THESIS_CHECK_RADIUS)


# --- Office floors (benchmark maps at real-robot scale) -----------------------------------------

def office_floor(width: float = 200.0, height: float = 200.0, resolution: float = 0.05,
                 seed: int = 0, *, room: float = 10.0, wall: float = 0.2, door: float = 1.2,
                 extra_doors: float = 0.5, furniture: tuple[int, int] = (2, 6)) -> OccupancyGrid:
    """A floor of square rooms: ``width`` x ``height`` [m] at ``resolution`` [m/cell], seeded.

    Rooms of ``room`` metres are separated by walls ``wall`` thick (the floor's outline too).
    Every wall between two rooms of a random spanning tree of the rooms has a door ``door``
    wide at a random place (so every room can be reached), and each other inner wall one with
    probability ``extra_doors`` (so there are loops and real route choices). Each room holds a
    number of desks, tables and shelves in ``furniture`` (axis-aligned rectangles of 0.5 to
    2.4 m), kept 1 m from the walls, so a free ring joins its doors. 200 x 200 m at 5 cm is
    4000 x 4000 = 16M cells, origin (0, 0).
    """
    rng = np.random.default_rng(seed)
    columns, rows = int(round(width / room)), int(round(height / room))
    if columns < 1 or rows < 1:
        raise ValueError(f'the floor must hold at least one {room} m room')
    cells_x, cells_y = int(round(width / resolution)), int(round(height / resolution))
    data = np.zeros((cells_y, cells_x), dtype=np.int8)

    def span(low: float, high: float, limit: int) -> slice:
        return slice(max(int(round(low / resolution)), 0), min(int(round(high / resolution)),
                                                               limit))

    half = wall / 2.0
    for k in range(columns + 1):  # walls along y, at x = k * room
        data[:, span(k * room - half, k * room + half, cells_x)] = OCCUPIED
    for k in range(rows + 1):  # walls along x, at y = k * room
        data[span(k * room - half, k * room + half, cells_y), :] = OCCUPIED
    # doors: a random spanning tree of the rooms (every room reachable), then extra doors
    parent = list(range(columns * rows))

    def root(r: int) -> int:
        while parent[r] != r:
            parent[r] = parent[parent[r]]
            r = parent[r]
        return r

    walls = [(cx, cy, 'x') for cx in range(columns - 1) for cy in range(rows)] + \
        [(cx, cy, 'y') for cx in range(columns) for cy in range(rows - 1)]
    order = rng.permutation(len(walls))
    for index in order:
        cx, cy, axis = walls[index]
        a = cy * columns + cx
        b = a + 1 if axis == 'x' else a + columns
        in_tree = root(a) != root(b)
        if in_tree:
            parent[root(a)] = root(b)
        if not in_tree and rng.random() >= extra_doors:
            continue
        along = rng.uniform(0.6, room - 0.6 - door)  # keep doors off the room corners
        if axis == 'x':  # the wall at x = (cx + 1) * room, between rooms (cx, cy), (cx + 1, cy)
            x = (cx + 1) * room
            data[span(cy * room + along, cy * room + along + door, cells_y),
                 span(x - half, x + half, cells_x)] = FREE
        else:
            y = (cy + 1) * room
            data[span(y - half, y + half, cells_y),
                 span(cx * room + along, cx * room + along + door, cells_x)] = FREE
    for cx in range(columns):
        for cy in range(rows):
            for _piece in range(int(rng.integers(furniture[0], furniture[1] + 1))):
                w, h = rng.uniform(0.5, 2.4), rng.uniform(0.5, 1.2)
                if rng.random() < 0.5:
                    w, h = h, w
                x0 = cx * room + rng.uniform(1.0, room - 1.0 - w)
                y0 = cy * room + rng.uniform(1.0, room - 1.0 - h)
                data[span(y0, y0 + h, cells_y), span(x0, x0 + w, cells_x)] = OCCUPIED
    return OccupancyGrid(data, resolution, (0.0, 0.0))


if __name__ == '__main__':
    scenario = thesis_scenario()
    for row in scenario.occupancy.data[::-1]:
        print(''.join('#' if v == OCCUPIED else '.' for v in row))
    print('circles (x, y, r) [m]:', [tuple(round(v, 2) for v in c) for c in scenario.circles])
