# Example trainers arrive with the agent (see docs/architecture.md).
