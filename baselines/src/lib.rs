//! Scripted baselines (in progress).
