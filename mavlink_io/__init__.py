"""mavlink_io"""
