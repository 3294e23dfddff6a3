"""mavplan.link.testing"""
