"""exowalk.hardware"""
