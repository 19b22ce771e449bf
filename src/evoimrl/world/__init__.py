"""The robot's world: floors, tasks, the robot's body and its retina (Sec. III-A, III-B)."""
