# One piece of a piecewise desired profile of one scalar channel.
# Times are relative to the HybridTrajectory header stamp.
uint8 KIND_CONSTANT = 0     # value = start_value (end_value must equal it)
uint8 KIND_CYCLOIDAL = 1    # start + (end - start) * (tau/D - sin(2 pi tau/D) / (2 pi)), tau = t - start_time
uint8 kind
float64 start_time          # [s]
float64 duration            # [s], > 0; +inf allowed for the last segment
float64 start_value         # [m] for motion channels, [N] for force channels
float64 end_value
