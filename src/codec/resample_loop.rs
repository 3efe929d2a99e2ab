//! Moving a loop onto a codec's frame grid. Skeleton.
