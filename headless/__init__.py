"""bingrasp.headless"""
