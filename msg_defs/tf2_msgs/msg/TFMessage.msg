# A batch of transforms, as carried on /tf and /tf_static: each one gives the pose of
# child_frame_id in header.frame_id at header.stamp.
geometry_msgs/TransformStamped[] transforms
