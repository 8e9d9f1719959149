"""rosbag2-layout MCAP bags: record, play, inspect, export, repair and offline re-run."""
