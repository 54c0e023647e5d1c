"""Independent numerical reference models used to check the ``stackercrane`` library."""
