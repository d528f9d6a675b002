# The sampled track centerline, published once (transient-local) by the plant.
# stamp: time of publication; frame_id: "world" (x, y horizontal, z up; the track starts at the origin heading +x).
std_msgs/Header header

# Arc length along the centerline (m), increasing.
float64[] s
# Centerline position (m).
float64[] x
float64[] y
# Heading of the centerline tangent against +x (rad), counter-clockwise positive.
float64[] heading
# Curvature (1/m), positive for a curve to the left.
float64[] curvature
# Superelevation of the outer rail over the inner rail (m), >= 0.
float64[] superelevation
# Track gauge (m).
float64 gauge
