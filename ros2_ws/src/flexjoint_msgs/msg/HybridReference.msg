# The desired trajectory sampled at one sample time, for plots.
std_msgs/Header header
uint64 step
float64[] y_desired          # [m]
float64[] y_desired_dot      # [m/s]
float64[] y_desired_ddot     # [m/s^2]
float64[] lambda_desired     # [N]
float64[] lambda_desired_dot # [N/s]
