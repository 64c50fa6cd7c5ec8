-- Records looked up by the path they were ingested from: an ingest asks which of its files
-- are already records, and the dashboard which findings are about rejected records only.
CREATE INDEX assets_by_path ON assets (source_path);
