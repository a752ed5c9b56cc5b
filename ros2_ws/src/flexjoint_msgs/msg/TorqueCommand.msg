# Joint-side actuator torques T (eq 2 of the paper), held by the plant over one sample period.
uint8 MODE_ANSWER = 0       # T_{k+1} answering the FlexJointState of sample `step`: the plant advances on it
uint8 MODE_HOLD = 1         # a holding torque T = -K (theta - psi) of the last state the controller saw (its
                            # watchdog, or its deactivation): answers no sample; the plant holds it, no advance
std_msgs/Header header      # stamp: time of the state sample it answers (MODE_HOLD: of the last state seen)
uint64 step                 # index k of the FlexJointState this command answers (MODE_HOLD: the last seen)
uint8 mode                  # MODE_ANSWER or MODE_HOLD
float64[] torque            # T_{k+1} [N m], one per joint
