# Parameters of the leveling controller (ros2 run crane_leveling controller --ros-args
#   --params-file crane_leveling/config/controller.params.yaml). SI units. See docs/controller.md.
/**:
  ros__parameters:
    law: paper               # paper | pid | none
    leveling_enabled: true   # false: locking cylinder holds d = 0, gamma = 0 (109)-(110)
    ts: 0.04                 # sampling period (s), the paper's 40 ms
    # ASSUMED placeholders until the vehicle file gives the NS1600A values:
    h_g: 1.0                 # cylinder lever arm (m), eq. (74)
    stroke_limit: 0.15       # max |retraction| (m)
    rate_limit: 0.05         # max |retraction rate| (m/s)
    vehicle_file: ""         # e.g. config/vehicles/ns1600a.yaml (dynamics.leveling overrides the three above)
    # PID comparison law (law: pid), gains ASSUMED (see crane_leveling/pid.py):
    pid_kp: 0.2              # rad/rad
    pid_ki: 10.0             # 1/s
    pid_kd: 0.002            # s
    # Fallbacks:
    stale_timeout: 0.1       # s; a sample older than this on receipt holds; 0 disables
    spacing_tolerance: 0.1   # fraction of ts accepted as stamp jitter
    pair_timeout: 0.08       # wall s a sensor message waits for its partner
