-- Whose file a picture is, asked by its content (a volunteer may preview their own videos'
-- frames, never another volunteer's): video frames by their blob.
CREATE INDEX video_frames_by_sha256 ON video_frames (sha256);
