"""Where the wheels will cross: future wheel contacts, their pixels, and top-down patches.

The self-supervised association of Sarvadevabhatla and TNUD: the image region seen at a frame's
time ``t_frame`` is paired with what the robot felt when its wheels later crossed that
ground. Pure functions on arrays (docs/architecture.md: labels do no I/O); the pose stream
is the robot's own (``pose`` or ``odometry``), never the simulator's truth.

- **Future wheel contacts** (:func:`future_wheel_contacts`). A wheel's contact is the point
  ``(+-wheelbase_m / 2, +-track_m / 2, 0)`` of the base frame (origin on the ground between
  the wheels, docs/frames.md) at the pose interpolated from the stream. Along each wheel's
  own path (its contact at the stream's poses, from ``t_frame`` on, piecewise linear) the
  contacts are sampled every ``step_m`` of that wheel's travelled distance up to
  ``lookahead_m``, each with the time it is crossed. Ground models (:data:`GROUND_MODELS`):
  ``pose`` puts a contact on the z = 0 plane of the base at the crossing time (heights follow
  the recorded pose); ``flat`` (Sarvadevabhatla's flat ground) projects it orthogonally onto the
  z = 0 plane of the base at ``t_frame``.
- **Projection** (:func:`project_points`) through ``K``, plumb_bob ``D`` and
  ``T_world_cam = T_world_base(t_frame) @ T_base_cam`` (:func:`camera_pose`). Points behind
  the camera, outside the image or occluded in the depth image are dropped and counted
  (:data:`PROJECTION_REASONS`).
- **Patches.** Rectangles on the ground model along a wheel's future path:
  :func:`ground_cell_patches` (Sarvadevabhatla's square grid cells, consecutive along the path of
  the wheels it is centred on, the left front wheel in the paper) and
  :func:`wheel_track_patches` (TNUD's wheel-track ROIs, eq. 6: the wheel's width between
  the bounds ``track_m / 2 -+ wheel_width_m / 2`` over a length ahead). A patch lies in the
  ground plane at its centre's crossing time (``pose``: the base's z = 0 plane then;
  ``flat``: the plane at ``t_frame``), its x axis along the robot's heading then. Its
  crossing interval ``[t_enter, t_exit]`` is exact for the piecewise-linear wheel paths:
  from the first moment any wheel's tyre (``wheel_width_m`` wide) overlaps it to the last
  (for a patch on the left track: the front-left wheel entering to the rear-left leaving).
- **Rectification** (:func:`rectify_patches`): a top-down image of fixed size per patch
  (row 0 farthest ahead, column 0 on the left), sampled with ``cv2.remap`` (bilinear) at a
  grid of ground points projected through the distortion, with a validity mask.

The parts, re-exported here: ``inputs`` (robot geometry, pose stream, camera pose, argument
checks), ``contacts``, ``projection``, ``patches`` and ``rectify``.
"""

from trav_nets.labels.footprint.contacts import WheelContacts, future_wheel_contacts
from trav_nets.labels.footprint.inputs import (
    FRONT_WHEELS,
    GROUND_MODELS,
    WHEEL_NAMES,
    PoseTrack,
    RobotGeometry,
    camera_pose,
    check_transform,
)
from trav_nets.labels.footprint.patches import (
    PATCH_KINDS,
    GroundPatches,
    concatenate_patches,
    ground_cell_patches,
    patches_along_path,
    wheel_track_patches,
)
from trav_nets.labels.footprint.projection import (
    BEHIND,
    KEPT,
    NO_POINT,
    OCCLUDED,
    OUTSIDE,
    PROJECTION_REASONS,
    VIEW_RADIUS_MARGIN,
    PointProjection,
    project_points,
)
from trav_nets.labels.footprint.rectify import RectifiedPatches, rectify_patches

__all__ = [
    "BEHIND",
    "FRONT_WHEELS",
    "GROUND_MODELS",
    "GroundPatches",
    "KEPT",
    "NO_POINT",
    "OCCLUDED",
    "OUTSIDE",
    "PATCH_KINDS",
    "PROJECTION_REASONS",
    "PointProjection",
    "PoseTrack",
    "RectifiedPatches",
    "RobotGeometry",
    "VIEW_RADIUS_MARGIN",
    "WHEEL_NAMES",
    "WheelContacts",
    "camera_pose",
    "check_transform",
    "concatenate_patches",
    "future_wheel_contacts",
    "ground_cell_patches",
    "patches_along_path",
    "project_points",
    "rectify_patches",
    "wheel_track_patches",
]
