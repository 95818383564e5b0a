//! Bond models (the Timoshenko-beam bond is tracked in its own issue; nothing is implemented yet).
