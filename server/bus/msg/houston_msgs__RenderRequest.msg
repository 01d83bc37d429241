# Request to the simulator: render a window of one camera now (sim/render); the reply is a
# sensor_msgs/Image of the window. width == 0: the whole image.
string camera
uint32 u0
uint32 v0
uint32 width
uint32 height
