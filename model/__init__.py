"""bingrasp.model"""
