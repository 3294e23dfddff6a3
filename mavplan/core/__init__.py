"""mavplan.core"""
