import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("EXOWALK_CACHE_DIR", "off")  # no disk cache in the suite; test_sim_speed turns it on
