"""exowalk.model"""
