"""exowalk.sim"""
