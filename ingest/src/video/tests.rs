//! Tests of the video module against ffprobe.
