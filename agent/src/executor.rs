//! Plan executor (being written).
