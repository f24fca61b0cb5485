"""In-memory fakes of every Mini device, scriptable and deterministic on a simulated clock."""
