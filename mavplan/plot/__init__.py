"""mavplan.plot"""
