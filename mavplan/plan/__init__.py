"""mavplan.plan"""
