//! Planning core (in progress).
