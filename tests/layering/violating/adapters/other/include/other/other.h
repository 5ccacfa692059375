// The fixture's second adapter.
