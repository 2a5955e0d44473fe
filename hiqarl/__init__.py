"""Hi-QARL core: configuration, run folders, Go1 model loading and experience collection."""
__version__ = "0.1.0"
