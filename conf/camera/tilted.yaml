# A camera drawn per episode from the episode's seed (arms/camera.py): keypoints are its image
# coordinates (world units at the depth of the scene's centre), keypoints_world the scene's.
# The ranges the camera-view goals are measured at: tilt up to 60 deg, perspective up to 0.3.
enabled: true
tilt: [0, 60]         # degrees between the image plane and the plane of motion, uniform
azimuth: [0, 360]     # degrees, direction in the plane of the axis the camera tilts about
perspective: [0, 0.3] # object extent / camera distance, uniform; 0 = orthographic
roll: [0, 0]          # degrees, counter-clockwise turn of the image about its centre
