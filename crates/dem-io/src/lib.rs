//! Scenario files, output and checkpoints.
