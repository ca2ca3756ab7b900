//! RGB ↔ YUV 4:2:0 conversion (BT.601, limited range, as H.264 streams usually are).
