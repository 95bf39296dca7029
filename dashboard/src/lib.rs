//! The slidewire dashboard (filled by the recording issue).
