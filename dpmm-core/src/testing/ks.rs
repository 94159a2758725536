//! SKELETON: to be written by the owner of dist/conjugate (testing helpers).
