"""Real robots' recordings in: rosbag2 MCAP files (profile `ros2`, CDR messages) → paperviz logs.

- bag: reading a bag with `mcap` and its CDR messages with `mcap-ros2-support`, without
  ROS: `bag_topics` (a bag's topics, whether each can be decoded), `check_bag` (decode
  every message; name the first topic that cannot be decoded, and why).
- messages: decoded ROS messages → paperviz messages: `sensor_msgs/msg/JointState` →
  `/hand/joints`, `sensor_msgs/msg/CompressedImage` and `sensor_msgs/msg/Image` →
  `/camera/image` (jpeg or png).
- options: `ImportOptions` and `VisionSetup` (what an import is told), `ImportReport`.
- convert: `import_bag`, a bag → a paperviz log. A ROS bag carries no paperviz curvature,
  so when it has frames and the import is given a calibration (or a `VisionSetup`, a
  scenario and paper, with `calibrate`, the function giving their calibration: the
  caller's `paperviz.sim.setup.calibration_for`), the vision pipeline runs over the frames
  and adds `/vision/curvature`.
- eye: that pipeline over a bag's frames. A camera may start with the sheet anywhere in
  view, or lose the dots in a fast move: a frame without every dot is searched whole for
  them (`paperviz.vision.tracking.acquire`) and tracking restarts from the dots found.
- upload: `convert_for_replay`, the same import with nothing to choose, for a server
  handed a raw upload: the topics found by type, the scenario and paper (and the time
  origin and joint names) from the bag's own `paperviz.synthetic` or `paperviz.setup`
  metadata, header stamps as the clock when they agree with the log times, a synthetic
  label carried into the log.

This package does not import the simulator: what it needs of a trial's set-up is passed in.

Times: a paperviz log's time is integer ns from an origin: by default the bag's first
message (its log time), with each message at its log time; `ImportOptions.clock="stamp"`
places each message at its header stamp instead and `start_ns` sets the origin. Each
message's `timestamp` field keeps the sensor's own clock (the ROS header stamp, or the
bag's log time when the stamp is zero).
"""
