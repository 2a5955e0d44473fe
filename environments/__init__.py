"""MushroomRL environments of hiqarl: the Go1 locomotion and navigation tasks."""
