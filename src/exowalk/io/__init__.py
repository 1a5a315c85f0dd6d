"""Files other tools read: fast column tables (``log.csv`` / ``log.parquet``) and the ROS 2
export (MCAP, rosbag2). Imports no simulator, so analysis code may use it."""
