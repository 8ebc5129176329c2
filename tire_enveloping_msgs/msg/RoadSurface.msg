std_msgs/Header header
float64 origin_x      # x of node (0, 0) [m]
float64 origin_y      # y of node (0, 0) [m]
float64 resolution_x  # node spacing along x, > 0 [m]
float64 resolution_y  # node spacing along y, > 0 [m]
uint32 size_x         # nodes along x, >= 2
uint32 size_y         # nodes along y, >= 2
float64[] z           # size_x * size_y heights, row-major: z[j * size_x + i] at (origin_x + i dx, origin_y + j dy)
