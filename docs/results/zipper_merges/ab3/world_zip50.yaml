zipper_distance_m: 50.0
