# Leveling cylinder setpoint from the controller (front and rear cylinders move together).

# stamp: the time at which the target applies (t0 + 4 ts: the newest sample's stamp + ts).
# frame_id: "chassis"
std_msgs/Header header

# Stamp of the newest sensor sample used to compute this setpoint (t0 + 3 ts).
builtin_interfaces/Time sample_stamp

# Target cylinder retraction d at header.stamp (m), eq. (103): d = h_g sin(gamma). Positive d rotates
# the chassis left side up relative to the arc plates (positive gamma, REP-103 roll sense).
# Between sample_stamp and header.stamp the plant ramps d linearly (104).
float64 retraction

# Retraction rate over the ramp (m/s), eq. (105): (d(t0+4ts) - d(t0+3ts)) / ts. Same sign as retraction.
float64 retraction_rate

# true: the locking cylinder holds d = 0, gamma = 0 (109)-(110); retraction and rate are then ignored.
bool locked
