# Linkage-angle sensor between the front leveling arc plate and the chassis.

# stamp: sample time; frame_id: "front_arc_plate"
std_msgs/Header header

# Rotation of the chassis relative to the front leveling arc plate about the chassis forward axis
# (rad), same sense as Inclinometer.roll: positive when the chassis is rotated left side up relative
# to the plate. The paper's alpha2 (99), i.e. gamma (75). chassis roll = arc plate roll + angle.
float64 angle
