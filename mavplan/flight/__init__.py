"""mavplan.flight"""
