# Joint-side actuator torques T (eq 2 of the paper), held by the plant over one sample period.
std_msgs/Header header      # stamp: time of the state sample it answers
uint64 step                 # index k of the FlexJointState this command answers
float64[] torque            # T_{k+1} [N m], one per joint
