"""exowalk.analysis"""
