"""mavplan.mission"""
