# Constant-velocity straight segments from random poses and headings: the heightmap-patch
# labels of the Manta thesis's successor (Pioneer 3-AT at 0.15 m/s). One segment per straight drive.
type: straight_segments
segments_per_recording: 50
segment_duration_s: 10.0
speed_m_s: 0.15
settle_s: 0.5                # at rest after placement, before the segment starts
stuck_window_s: 3.0          # a segment ends early after this long without progress
stuck_min_progress_m: 0.03
capsize_deg: 60.0
clearance_m: 0.5
max_start_slope_deg: 90.0    # start anywhere (the labels decide what is traversable)
edge_margin_m: 0.4
min_judged_s: 2.0            # a segment cut by the map edge before this is "unknown"
