"""A tf transform tree in time, as tf2's BufferCore keeps it, in plain Python and numpy.

Conventions (REP-103, REP-105): a :class:`Transform` ``parent -> child`` is the child frame's
origin (translation t [m]) and orientation (unit quaternion q = (x, y, z, w)) in the parent
frame, so a point p given in the child frame is ``R(q) p + t`` in the parent frame. Times are
integer nanoseconds (docs/architecture.md, "Timing"); frame ids are strings without a leading
'/' (one is stripped, as tf2 strips it from incoming transforms).

The tree is keyed by child frame: each child has one parent and either one static transform
(valid at every time, ``/tf_static``) or a time-ordered cache of dynamic ones (``/tf``) that
keeps the last ``cache_time`` [s] before its newest stamp. :meth:`TransformBuffer.lookup_transform`
``(target, source, t)`` returns ``target -> source`` (it maps points from the source frame into
the target frame): it walks both frames up to their common ancestor and composes the links
there, each link interpolated at t between the two stamps that bracket it (translation
linearly, rotation by slerp). t = 0 means the latest common time, as in tf2: the latest time at
which every dynamic link of the chain has data (static links do not count; 0 if every link is
static).

Where this differs from tf2, on purpose, to stay small: a frame whose parent changes, or that
changes between static and dynamic, starts over (its earlier history is dropped; tf2 keeps a
parent per stamp); a transform with a stamp already in the cache replaces it; a transform that
would close a loop is refused when it arrives (tf2 finds the loop at lookup time); lookups
strip a leading '/' too (tf2 refuses it there).

Errors are one family (:class:`TransformError`) with tf2's kinds: :class:`FrameLookupError` (an
unknown frame; also a builtin ``LookupError``), :class:`ConnectivityError` (no common
ancestor), :class:`ExtrapolationError` (a time outside a link's cache, the range it holds in
the message), :class:`InvalidArgumentError` (a malformed transform or argument; also a
``ValueError``).
"""

from __future__ import annotations

import bisect
import math
import threading
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np

from wmr_common.geometry import yaw_from_quaternion, yaw_quaternion
from wmr_common.stamps import NS

__all__ = ['DEFAULT_CACHE_TIME', 'ConnectivityError', 'ExtrapolationError', 'FrameLookupError',
           'InvalidArgumentError', 'PlanarPose', 'Transform', 'TransformBuffer',
           'TransformError', 'check_frames', 'checked_rotation', 'compose', 'identity', 'inverse',
           'interpolate', 'planar_pose', 'quaternion_multiply', 'rotation_matrix', 'slerp',
           'strip_frame', 'transform_planar_pose', 'transform_point', 'transform_points',
           'transform_pose']

DEFAULT_CACHE_TIME = 10.0  # [s] how far back each dynamic link is kept (tf2's BufferCore default)
# tf2 refuses a rotation whose squared norm is further than this from 1; within it, normalised
QUATERNION_TOLERANCE = 0.01


class TransformError(Exception):
    """Any tf failure (tf2's TransformException)."""


class FrameLookupError(TransformError, LookupError):
    """A frame the buffer has never heard of (tf2's LookupException)."""


class ConnectivityError(TransformError):
    """The two frames are in different trees: no common ancestor (tf2's ConnectivityException)."""


class ExtrapolationError(TransformError):
    """The time asked for is outside the data of a link on the way (tf2's
    ExtrapolationException); the message names the link and the range it holds."""


class InvalidArgumentError(TransformError, ValueError):
    """A malformed transform or argument: empty or equal frame ids, a non-finite value, a
    rotation that is not a unit quaternion, a negative time, a loop (tf2's
    InvalidArgumentException)."""


@dataclass(frozen=True)
class Transform:
    """``parent -> child``: the child frame's origin and orientation in the parent frame, at
    ``stamp_ns`` [ns] (0 for a static transform, or when the time does not matter)."""

    parent_frame: str
    child_frame: str
    translation: tuple[float, float, float]  # [m] x, y, z
    rotation: tuple[float, float, float, float]  # unit quaternion x, y, z, w
    stamp_ns: int = 0


class PlanarPose(NamedTuple):
    """A frame's pose in the plane of another: x, y [m], yaw [rad] in (-pi, pi], at stamp_ns."""

    x: float
    y: float
    yaw: float
    stamp_ns: int


# --- frames and values ----------------------------------------------------------------------------

def strip_frame(frame: str) -> str:
    """The frame id without a leading '/' (tf2 strips it: '/map' is 'map')."""
    return frame[1:] if frame.startswith('/') else frame


def check_frames(parent_frame: str, child_frame: str) -> None:
    """Raises InvalidArgumentError (a ValueError) unless both frame ids are set and differ."""
    if not parent_frame or not child_frame:
        raise InvalidArgumentError(f"frame ids must not be empty, got '{parent_frame}' -> "
                                   f"'{child_frame}'")
    if parent_frame == child_frame:
        raise InvalidArgumentError(f"a transform needs two frames, got '{parent_frame}' twice")


def checked_rotation(rotation: Any) -> tuple[float, float, float, float]:
    """The quaternion (x, y, z, w) normalised to unit length.

    Raises:
        InvalidArgumentError: not four finite numbers, or its squared norm is further than
            QUATERNION_TOLERANCE from 1 (zero, or far from a rotation: tf2 refuses these too).
    """
    q = np.asarray(rotation, dtype=float).reshape(-1)
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise InvalidArgumentError(f'rotation must be four finite numbers (x, y, z, w), got '
                                   f'{tuple(rotation)}')
    norm_squared = float(q @ q)
    if abs(norm_squared - 1.0) > QUATERNION_TOLERANCE:
        raise InvalidArgumentError(
            f'rotation {tuple(float(v) for v in q)} is not a unit quaternion: its norm is '
            f'{math.sqrt(norm_squared):g}')
    return tuple(float(v) for v in q / math.sqrt(norm_squared))


def _checked_transform(transform: Transform) -> Transform:
    """The transform with its frames stripped, checked, and its rotation normalised."""
    parent, child = strip_frame(transform.parent_frame), strip_frame(transform.child_frame)
    check_frames(parent, child)
    translation = np.asarray(transform.translation, dtype=float).reshape(-1)
    if translation.shape != (3,) or not np.all(np.isfinite(translation)):
        raise InvalidArgumentError(f"translation of '{parent}' -> '{child}' must be three finite "
                                   f'numbers [m], got {tuple(transform.translation)}')
    if transform.stamp_ns < 0:
        raise InvalidArgumentError(f"stamp of '{parent}' -> '{child}' must be >= 0 ns, got "
                                   f'{transform.stamp_ns}')
    return Transform(parent, child, tuple(float(v) for v in translation),
                     checked_rotation(transform.rotation), int(transform.stamp_ns))


def _seconds(time_ns: int) -> str:
    return f'{time_ns / NS:.9f} s'


# --- the math -------------------------------------------------------------------------------------

def quaternion_multiply(a: Any, b: Any) -> np.ndarray:
    """Hamilton product a * b of quaternions (x, y, z, w): the rotation b, then a."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def rotation_matrix(q: Any) -> np.ndarray:
    """The 3 x 3 rotation matrix R of the unit quaternion q = (x, y, z, w)."""
    x, y, z, w = q
    return np.array([[1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
                     [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
                     [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)]])


def slerp(q0: Any, q1: Any, fraction: float) -> np.ndarray:
    """Spherical linear interpolation from q0 (fraction 0) to q1 (fraction 1), the short way.

    q(f) = (sin((1 - f) theta) q0 + sin(f theta) q1) / sin(theta), cos(theta) = q0 . q1, with
    q1 negated when q0 . q1 < 0 (q and -q are one rotation); nearly parallel quaternions are
    interpolated linearly and normalised (sin(theta) ~ 0).
    """
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    cos_theta = float(q0 @ q1)
    if cos_theta < 0.0:
        q1, cos_theta = -q1, -cos_theta
    if cos_theta > 0.9995:
        q = q0 + fraction * (q1 - q0)
    else:
        theta = math.acos(cos_theta)
        q = (math.sin((1.0 - fraction) * theta) * q0 + math.sin(fraction * theta) * q1) \
            / math.sin(theta)
    return q / np.linalg.norm(q)


def _tuple(values: np.ndarray) -> tuple:
    return tuple(float(v) for v in values)


def identity(frame: str, stamp_ns: int = 0) -> Transform:
    """``frame -> frame``: no translation, no rotation."""
    return Transform(frame, frame, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), stamp_ns)


def compose(a: Transform, b: Transform) -> Transform:
    """``a.parent -> b.child`` from a = ``A -> B`` and b = ``B -> C``: R = R_a R_b,
    t = R_a t_b + t_a (a point in C mapped into B by b, then into A by a). Stamped as a."""
    if a.child_frame != b.parent_frame:
        raise InvalidArgumentError(f"cannot compose '{a.parent_frame}' -> '{a.child_frame}' with "
                                   f"'{b.parent_frame}' -> '{b.child_frame}'")
    translation = rotation_matrix(a.rotation) @ np.asarray(b.translation) \
        + np.asarray(a.translation)
    rotation = quaternion_multiply(a.rotation, b.rotation)
    return Transform(a.parent_frame, b.child_frame, _tuple(translation),
                     _tuple(rotation / np.linalg.norm(rotation)), a.stamp_ns)


def inverse(transform: Transform) -> Transform:
    """``child -> parent``: R^T and -R^T t (q's conjugate for the unit quaternion q)."""
    x, y, z, w = transform.rotation
    translation = -(rotation_matrix(transform.rotation).T @ np.asarray(transform.translation))
    return Transform(transform.child_frame, transform.parent_frame, _tuple(translation),
                     (-x, -y, -z, w), transform.stamp_ns)


def interpolate(before: Transform, after: Transform, time_ns: int) -> Transform:
    """The link at ``time_ns`` between two stamps of it, before.stamp_ns <= time_ns <=
    after.stamp_ns: translation linearly, rotation by :func:`slerp`, with the fraction
    f = (time - before) / (after - before)."""
    span = after.stamp_ns - before.stamp_ns
    fraction = (time_ns - before.stamp_ns) / span if span else 0.0
    translation = (1.0 - fraction) * np.asarray(before.translation) \
        + fraction * np.asarray(after.translation)
    return Transform(before.parent_frame, before.child_frame, _tuple(translation),
                     _tuple(slerp(before.rotation, after.rotation, fraction)), time_ns)


def transform_points(transform: Transform, points: Any) -> np.ndarray:
    """(n, 3) or (n, 2) points [m] given in ``transform.child_frame``, in
    ``transform.parent_frame``: R p + t for every row. 2-D points are taken at z = 0 and come
    back as their x, y in the parent (a projection when the transform tilts the plane)."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise ValueError(f'points must be an (n, 2) or (n, 3) array, got shape {points.shape}')
    rotation = rotation_matrix(transform.rotation)
    translation = np.asarray(transform.translation)
    if points.shape[1] == 2:
        return points @ rotation[:2, :2].T + translation[:2]
    return points @ rotation.T + translation


def transform_point(transform: Transform, point: Any) -> tuple[float, ...]:
    """One point (x, y) or (x, y, z) [m] in the child frame, in the parent frame (as
    :func:`transform_points`)."""
    return _tuple(transform_points(transform, np.asarray(point, dtype=float).reshape(1, -1))[0])


def transform_pose(transform: Transform, position: Any, rotation: Any
                   ) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """A pose (position [m], unit quaternion) in the child frame, in the parent frame:
    (R p + t, q_transform * q)."""
    moved = transform_point(transform, np.asarray(position, dtype=float).reshape(3))
    turned = quaternion_multiply(transform.rotation, checked_rotation(rotation))
    return moved, _tuple(turned / np.linalg.norm(turned))


def transform_planar_pose(transform: Transform, pose: Any) -> tuple[float, float, float]:
    """A planar pose (x [m], y [m], yaw [rad]) in the child frame, in the parent frame: the
    pose's x, y at z = 0 mapped by the transform, its heading the yaw of q_transform * q_yaw
    (yaw + the transform's yaw, in (-pi, pi], for a transform about z)."""
    x, y, yaw = pose
    (px, py, _), rotation = transform_pose(transform, (x, y, 0.0), yaw_quaternion(yaw))
    return px, py, float(yaw_from_quaternion(*rotation))


def planar_pose(transform: Transform) -> PlanarPose:
    """The child frame's pose in the plane of the parent: (x, y, yaw, stamp_ns)."""
    x, y, _ = transform.translation
    return PlanarPose(x, y, float(yaw_from_quaternion(*transform.rotation)), transform.stamp_ns)


# --- the tree -------------------------------------------------------------------------------------

class _Link:
    """The transforms ``parent -> child`` of one child frame: one static transform, or the
    dynamic ones in stamp order (``stamps[i]`` is ``transforms[i].stamp_ns``)."""

    def __init__(self, parent: str, static: Transform | None = None) -> None:
        self.parent = parent
        self.static = static
        self.stamps: list[int] = []
        self.transforms: list[Transform] = []

    def latest_ns(self) -> int:
        """The newest stamp, 0 for a static link."""
        return self.stamps[-1] if self.stamps else 0

    def insert(self, transform: Transform, cache_time_ns: int) -> bool:
        """Add a dynamic transform in stamp order (replacing one with the same stamp) and drop
        what is older than cache_time_ns before the newest; False (not added) when it is itself
        that old."""
        stamp = transform.stamp_ns
        if self.stamps and stamp < self.stamps[-1] - cache_time_ns:
            return False
        index = bisect.bisect_left(self.stamps, stamp)
        if index < len(self.stamps) and self.stamps[index] == stamp:
            self.transforms[index] = transform
        else:
            self.stamps.insert(index, stamp)
            self.transforms.insert(index, transform)
        stale = bisect.bisect_left(self.stamps, self.stamps[-1] - cache_time_ns)
        del self.stamps[:stale], self.transforms[:stale]
        return True

    def at(self, time_ns: int) -> Transform:
        """The link at time_ns (> 0): static, an exact stamp, or interpolated between the two
        stamps around it. Raises ExtrapolationError outside the stamps held."""
        if self.static is not None:
            return replace(self.static, stamp_ns=time_ns)
        name = f"'{self.parent}' -> '{self.transforms[0].child_frame}'"
        earliest, latest = self.stamps[0], self.stamps[-1]
        if earliest == latest and time_ns != latest:
            raise ExtrapolationError(f'{name} has data at {_seconds(latest)} only, not at '
                                     f'{_seconds(time_ns)}')
        if time_ns > latest:
            raise ExtrapolationError(
                f'extrapolation into the future: {_seconds(time_ns)} is after the data of {name}, '
                f'which spans [{_seconds(earliest)}, {_seconds(latest)}]')
        if time_ns < earliest:
            raise ExtrapolationError(
                f'extrapolation into the past: {_seconds(time_ns)} is before the data of {name}, '
                f'which spans [{_seconds(earliest)}, {_seconds(latest)}]')
        index = bisect.bisect_left(self.stamps, time_ns)
        if self.stamps[index] == time_ns:
            return self.transforms[index]
        return interpolate(self.transforms[index - 1], self.transforms[index], time_ns)


class TransformBuffer:
    """The transform tree of every frame heard of, static and dynamic (tf2's BufferCore).

    Thread-safe: a listener may feed it from one thread while nodes look up from another.

    Args:
        cache_time: how long [s] each dynamic link keeps its past, counted back from its newest
            stamp.
    """

    def __init__(self, cache_time: float = DEFAULT_CACHE_TIME) -> None:
        if not (math.isfinite(cache_time) and cache_time > 0.0):
            raise ValueError(f'cache_time must be a finite number > 0 s, got {cache_time}')
        self.cache_time_ns = round(cache_time * NS)
        self._links: dict[str, _Link] = {}  # child frame -> its link to its parent
        self._lock = threading.Lock()

    # ------------------------------------------------------------------ input
    def set_transform(self, transform: Transform, is_static: bool = False) -> bool:
        """Add ``parent -> child`` (static: for all time, its stamp ignored).

        Returns False, the transform ignored, when it is a dynamic one older than cache_time
        before its link's newest (tf2's TF_OLD_DATA).

        Raises:
            InvalidArgumentError: empty or equal frames, a non-finite translation, a rotation
                that is not a unit quaternion (within QUATERNION_TOLERANCE), a negative stamp,
                or a parent that is the child's own descendant (a loop).
        """
        transform = _checked_transform(transform)
        parent, child = transform.parent_frame, transform.child_frame
        with self._lock:
            ancestor = parent
            while ancestor in self._links:
                ancestor = self._links[ancestor].parent
                if ancestor == child:
                    raise InvalidArgumentError(f"'{parent}' -> '{child}' would close a loop: "
                                               f"'{parent}' is below '{child}' in the tree")
            link = self._links.get(child)
            if is_static:
                self._links[child] = _Link(parent, replace(transform, stamp_ns=0))
                return True
            if link is None or link.parent != parent or link.static is not None:
                link = self._links[child] = _Link(parent)
            return link.insert(transform, self.cache_time_ns)

    def clear(self) -> None:
        """Forget every transform (tf2_ros does this when time jumps back)."""
        with self._lock:
            self._links.clear()

    # ------------------------------------------------------------------ queries
    def frames(self) -> list[str]:
        """Every frame heard of (children and parents), sorted."""
        with self._lock:
            return sorted(set(self._links) | {link.parent for link in self._links.values()})

    def lookup_transform(self, target_frame: str, source_frame: str, time_ns: int = 0
                         ) -> Transform:
        """``target -> source`` at time_ns [ns] (0: the latest common time): the transform that
        maps points given in the source frame into the target frame, stamped with the time used.
        A frame in itself is the identity, known or not (as tf2), stamped time_ns or, for 0, the
        frame's newest stamp.

        Raises:
            FrameLookupError: a frame is unknown.
            ConnectivityError: the frames have no common ancestor.
            ExtrapolationError: a link on the way has no data at that time.
            InvalidArgumentError: an empty frame id or a negative time.
        """
        target, source = strip_frame(target_frame), strip_frame(source_frame)
        if time_ns < 0:
            raise InvalidArgumentError(f'time must be >= 0 ns (0: the latest), got {time_ns}')
        with self._lock:
            if target == source and target:
                link = self._links.get(target)
                return identity(target, time_ns or (link.latest_ns() if link else 0))
            up_source, up_target = self._paths(target, source)
            if time_ns == 0:
                time_ns = self._latest_common_ns(up_source + up_target)
            try:
                ancestor_source = self._to_ancestor(up_source, source, time_ns)
                ancestor_target = self._to_ancestor(up_target, target, time_ns)
            except ExtrapolationError as error:
                raise ExtrapolationError(f"cannot transform '{source}' into '{target}' at "
                                         f'{_seconds(time_ns)}: {error}') from None
        return replace(compose(inverse(ancestor_target), ancestor_source), stamp_ns=time_ns)

    def can_transform(self, target_frame: str, source_frame: str, time_ns: int = 0) -> bool:
        """Whether :meth:`lookup_transform` would succeed (tf2's canTransform)."""
        try:
            self.lookup_transform(target_frame, source_frame, time_ns)
        except TransformError:
            return False
        return True

    def latest_common_time(self, target_frame: str, source_frame: str) -> int:
        """The latest time [ns] at which every dynamic link between the frames has data (0 when
        all are static): what a lookup at time 0 uses. Raises as :meth:`lookup_transform`."""
        target, source = strip_frame(target_frame), strip_frame(source_frame)
        with self._lock:
            if target == source and target:
                link = self._links.get(target)
                return link.latest_ns() if link else 0
            up_source, up_target = self._paths(target, source)
            return self._latest_common_ns(up_source + up_target)

    # ------------------------------------------------------------------ the walk (lock held)
    def _chain(self, frame: str, role: str) -> list[str]:
        """The frame and its ancestors up to its root, in that order."""
        if not frame:
            raise InvalidArgumentError(f'{role} must not be empty')
        if frame not in self._links and not any(link.parent == frame
                                                for link in self._links.values()):
            raise FrameLookupError(f"{role} '{frame}' does not exist (frames: "
                                   f"{', '.join(self._known()) or 'none'})")
        chain = [frame]
        while chain[-1] in self._links:
            chain.append(self._links[chain[-1]].parent)
        return chain

    def _known(self) -> list[str]:
        return sorted(set(self._links) | {link.parent for link in self._links.values()})

    def _paths(self, target: str, source: str) -> tuple[list[str], list[str]]:
        """The frames below the common ancestor on the source's side and on the target's side
        (each frame stands for its link to its parent)."""
        up_source = self._chain(source, 'source_frame')
        up_target = self._chain(target, 'target_frame')
        on_target = set(up_target)
        ancestor = next((frame for frame in up_source if frame in on_target), None)
        if ancestor is None:
            raise ConnectivityError(
                f"'{target}' and '{source}' are not connected: '{target}' is in the tree of "
                f"'{up_target[-1]}', '{source}' in that of '{up_source[-1]}'")
        return up_source[:up_source.index(ancestor)], up_target[:up_target.index(ancestor)]

    def _latest_common_ns(self, frames: list[str]) -> int:
        stamps = [self._links[frame].latest_ns() for frame in frames
                  if self._links[frame].static is None]
        return min(stamps) if stamps else 0

    def _to_ancestor(self, frames: list[str], start: str, time_ns: int) -> Transform:
        """``ancestor -> start``: the links of ``frames`` (start first) composed at time_ns."""
        result = identity(start, time_ns)
        for frame in frames:
            result = compose(self._links[frame].at(time_ns), result)
        return result
