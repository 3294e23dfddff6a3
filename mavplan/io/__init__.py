"""mavplan.io"""
