//! Skeleton: this crate is being written (see the open issues). It exports nothing yet.
