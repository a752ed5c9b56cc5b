# The contiguous, ordered segments of one scalar channel (a motion coordinate y_i or a contact force lambda_j).
# After the last segment the channel holds its last end_value.
string name
TrajectorySegment[] segments
