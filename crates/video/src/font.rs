//! A small built-in 5×7 bitmap font for overlay text (digits, upper-case letters, a few symbols).
