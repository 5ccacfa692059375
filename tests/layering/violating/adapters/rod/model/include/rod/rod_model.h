// A header of the fixture's lowest rod stage.
