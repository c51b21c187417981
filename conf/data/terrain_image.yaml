# Image patches with what the wheels felt there (Sarvadevabhatla's and TNUD's self-supervision):
# rectified top-down ground patches along the wheels' future paths, each paired with the
# speed-normalised vibration cost of the IMU window in which its wheel crossed it.
# Default data set: a simulated park (Pioneer 3-AT, random goals, camera on, uniform and
# non-uniform lighting alternating on each world), simulated into default_recordings_dir
# when absent. Real data: data.recordings_dir=<recordings with frames, imu and pose>.
# Split by world: both lightings of a world are in one split. docs/vision.md.
defaults:
  - /world@simulate.world: park
  - /robot@simulate.robot: pioneer3at
  - /driver@simulate.driver: random_goals
  - _self_

_target_: trav_nets.data_modules.PatchDataModule
_convert_: all
default_recordings_dir: ${paths.data_dir}/patches_park
recordings_dir: ${.default_recordings_dir}
generate: auto
simulate:
  recordings: 48                # 24 worlds (2 lightings each): 8 worlds were too few to generalise (docs/vision.md §7)
  seed: 0
  duration_s: 40.0
  camera: true
  lighting: alternate          # uniform and non-uniform in turn: each world under both
  recordings_per_world: 2
  workers: 2
  progress: true
cache_dir: ${paths.cache_dir}
target: vibration              # vibration (self-supervised) | class (labels: meta.terrain / sim class map)
patch_kind: cell               # cell (Sarvadevabhatla's grid cells) | wheel_track (TNUD's ROIs)
patch_m: 0.3                   # patch side on the ground, m
patch_px: 64                   # rectified patch side, pixels
lookahead_m: 5.0               # how far along the future path patches are cut
min_distance_m: 1.0            # camera distance of the patch centre, m
max_distance_m: 6.0
patches_per_frame: 6           # at most, spread over distance
frame_stride: 1
ground: pose                   # pose (recorded heights) | flat (Sarvadevabhatla)
pose_stream: pose              # pose | odometry: the robot's own, never truth/
window_s: 1.7                  # the vibration window centred on the crossing (the speed fit's)
rate_hz: null
cost: amplitude_distance       # amplitude_distance (TNUD eq. 10) | band_power (1-30 Hz)
min_speed_m_s: 0.2             # patches crossed slower are dropped (the speed normalisation is flat from 0.18 m/s)
wheels: [fl, fr]               # the tracks the patches follow
margin_px: 0                   # pixels of ground around each patch in its image (the CNN pools the patch's own cells)
class_labels: patch            # patch: the class under a training patch's centre | cells: under each of its 8 px cells (target=class)
speed_normalisation: auto      # auto: conf/vibration/<robot>.yaml | a file | none
val_worlds: 0.15
test_worlds: 0.2
split_seed: 0
test_all_recordings: false
augment:                       # training patches only, per patch (lighting robustness; docs/vision.md)
  _target_: trav_nets.data_modules.augment.photometric_augmentation
  brightness: 0.4
  contrast: 0.4
  saturation: 0.4
  hue: 0.05
  illuminant: 0.1              # per-channel gains exp(+-0.1): the light's colour (von Kries)
  shadow_p: 0.5
  shadow_strength: [0.3, 0.9]  # a sunlit/shaded ratio up to 10x, as under a clear sky
  shadow_tint: 0.2             # the light left in a shadow (the sky's) has another colour
  shadow_stripe_p: 0.3         # stripes: the shadows of trunks and poles
  scale: [0.7, 1.4]
  mirror_p: 0.0                # left-right mirror (about the forward axis)
  shadow_whole_p: 0.0          # shadows (not stripes) that cover the whole patch: a building's or canopy's shade
  shadow_flatten: [0.0, 0.0]   # fraction of the fine shading detail a shadow removes (the low sun's relief)
  shadow_flatten_sigma_px: 6.0 # the scale of that detail, px (about 0.03 m at 64 px / 0.3 m)
  exposure_stops: [0.0, 0.0]   # a gain 2**u common to R, G, B, u uniform in [lo, hi] stops (shade, exposure)
border_paste_p: 0.0            # mixed patches: a border strip from another training patch (augment.paste_borders)
border_paste_max: 0.4          # its largest width, fraction of the side (< 0.5: never the centre)
batch_size: 128
num_workers: 0
pin_memory: false
