//! The quick and full robot study (filled below).
