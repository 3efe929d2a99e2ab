//! Filters (stub).
