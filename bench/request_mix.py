"""The request shape of the agent, shared by bench/bench_reasoner.py and scripts/load_test.py:
4 frontiers, each with up to 4 objects drawn from common household categories."""

FRONTIERS = 4
MAX_OBJECTS_PER_FRONTIER = 4
VOCAB = [
    "chair", "sofa", "potted plant", "bed", "toilet", "tv", "dining table", "oven", "sink",
    "refrigerator", "book", "clock", "vase", "cup", "bottle", "lamp", "desk", "dresser", "shelf",
    "side table", "coffee table", "laptop", "painting", "pillow", "microwave", "toaster",
    "bathtub", "shower", "towel", "stool", "ottoman", "candle", "box", "kettle",
]  # fmt: skip
TARGETS = ["chair", "sofa", "potted plant", "bed", "toilet", "tv"]
