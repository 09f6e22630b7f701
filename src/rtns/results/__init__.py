"""Results: the Result object, netCDF and JSON files, written atomically."""
