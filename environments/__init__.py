"""MushroomRL environments of hiqarl: the Go1 locomotion task (and, later, navigation)."""
