"""bingrasp.dataset"""
