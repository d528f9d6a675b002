# Status of the leveling controller (or of the plant's setpoint supervision), one per sample.

uint8 ACTIVE=0   # leveling law running, setpoints computed from valid samples
uint8 LOCKED=1   # cylinders locked: d = 0, gamma = 0 (leveling off, or too many missed setpoints)
uint8 FAULT=2    # sensor data missing/invalid/stale: documented fallback in use (hold or lock)

# stamp: stamp of the sample this status refers to
std_msgs/Header header
uint8 mode
# Name of the control law in use: "paper", "pid" or "none".
string law

# Extrapolated sensor values at the target time (rad), eqs. (100)-(101).
float64 predicted_roll
float64 predicted_linkage_angle
# Commanded gamma (rad), eq. (102), and retraction (m) / rate (m/s), eqs. (103), (105).
float64 commanded_gamma
float64 commanded_retraction
float64 commanded_retraction_rate
# true if the last command was clipped to the stroke or rate limit.
bool clipped

# Cumulative counters since start.
uint32 samples_received
uint32 missed_samples
uint32 invalid_samples
uint32 stale_samples
uint32 clipped_count
uint32 fallback_count

# Human-readable explanation of the current mode, e.g. "fewer than 4 samples: holding".
string detail
