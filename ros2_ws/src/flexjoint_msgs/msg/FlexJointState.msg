# State of a flexible-joint robot at one sample, as the plant measures it.
# Angles in rad, rates in rad/s. psi is the rotor angle divided by the gear ratio (the paper's psi),
# so theta - psi is the spring deflection.
std_msgs/Header header      # stamp: simulation time t_k
uint64 step                 # sample index k
float64[] theta             # link angles theta_k [rad]
float64[] theta_dot         # link rates [rad/s]
float64[] psi               # rotor angles / gear ratio [rad]
float64[] psi_dot           # rotor rates / gear ratio [rad/s]
float64[] contact_force     # the plant's true contact force lambda [N], one per constraint
float64[] torque            # the joint torque T the plant held over [t_(k-1), t_k] [N m] (k = 0: the initial
                            # holding torque); empty if unknown. A restarting controller starts from it.
