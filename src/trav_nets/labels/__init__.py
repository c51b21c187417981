"""Self-supervised labellers: pure functions from the robot's own streams to labels.

``footprint``: where the wheels will cross (future wheel contacts from the pose stream),
their pixels in a frame (distortion, occlusion), and rectified top-down ground patches
(Sarvadevabhatla's grid cells, TNUD's wheel-track ROIs) with their crossing intervals.
``advancement``: labels along straight segments (Chavez-Garcia et al. 2018);
``manta_thesis``: the Manta thesis's runs (reached the goal within the limit), their path squares and
Table 1's CSV.
``vibration``: labelled proprioceptive windows (terrain class, speed, yaw rate, drops
counted) from recordings' samples, and the speed normalisation of a vibration cost
(``trav_nets.data_modules.vibration`` reads the recordings).
"""

from trav_nets.labels.advancement import AdvancementLabels, advancement_labels
from trav_nets.labels.footprint import (
    GROUND_MODELS,
    PROJECTION_REASONS,
    WHEEL_NAMES,
    GroundPatches,
    PointProjection,
    PoseTrack,
    RectifiedPatches,
    RobotGeometry,
    WheelContacts,
    camera_pose,
    concatenate_patches,
    future_wheel_contacts,
    ground_cell_patches,
    patches_along_path,
    project_points,
    rectify_patches,
    wheel_track_patches,
)
from trav_nets.labels.manta_thesis import (
    MantaThesisTrial,
    path_square_patch,
    read_trials_csv,
    trial_from_segment,
    trial_label,
    write_trials_csv,
)
from trav_nets.labels.vibration import (
    DEFAULT_CHANNELS,
    DEFAULT_WINDOW_S,
    DROP_REASONS,
    VERTICAL_CHANNEL,
    RecordingSamples,
    SpeedFit,
    VibrationWindows,
    fit_class_speed_normalisation,
    fit_speed_power_law,
    label_windows,
    speed_normalised_cost,
)

__all__ = [
    "GROUND_MODELS",
    "PROJECTION_REASONS",
    "WHEEL_NAMES",
    "GroundPatches",
    "PointProjection",
    "PoseTrack",
    "RectifiedPatches",
    "RobotGeometry",
    "WheelContacts",
    "camera_pose",
    "concatenate_patches",
    "future_wheel_contacts",
    "ground_cell_patches",
    "patches_along_path",
    "project_points",
    "rectify_patches",
    "wheel_track_patches",
    "AdvancementLabels",
    "MantaThesisTrial",
    "advancement_labels",
    "path_square_patch",
    "read_trials_csv",
    "trial_from_segment",
    "trial_label",
    "write_trials_csv",
    "DEFAULT_CHANNELS",
    "DEFAULT_WINDOW_S",
    "DROP_REASONS",
    "VERTICAL_CHANNEL",
    "RecordingSamples",
    "SpeedFit",
    "VibrationWindows",
    "fit_class_speed_normalisation",
    "fit_speed_power_law",
    "label_windows",
    "speed_normalised_cost",
]
