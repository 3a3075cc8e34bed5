# No camera: keypoints are the world coordinates of the scene (x, y for planar arms, x, y, z
# for spatial ones). The default; files made with it hold no camera arrays.
enabled: false
tilt: [0, 0]          # degrees between the image plane and the plane of motion, uniform
azimuth: [0, 360]     # degrees, direction in the plane of the axis the camera tilts about
perspective: [0, 0]   # object extent / camera distance, uniform; 0 = orthographic
roll: [0, 0]          # degrees, counter-clockwise turn of the image about its centre
