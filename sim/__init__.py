"""bingrasp.sim"""
