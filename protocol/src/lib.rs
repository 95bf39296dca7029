//! The wire protocol of slidewire (filled by the agents issue).
