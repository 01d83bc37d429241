# Request to the simulator: put the ChArUco calibration plate into an arm's jaws, in its
# nominal grip (sim/plate); an empty arm takes it away. The board: squares along x and y, the
# square's and the marker's side (m), the ArUco dictionary (a cv2.aruco DICT_* name).
string arm
uint32 squares_x
uint32 squares_y
float64 square_m
float64 marker_m
string dictionary
