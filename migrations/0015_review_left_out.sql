-- A maintainer may accept a contribution without some of its files: the decision's event
-- names them, and a release of the contribution holds the others. What is left out is what
-- the contribution's latest decision left out; earlier events keep theirs as history.
CREATE TABLE review_left_out (
    event_id  INTEGER NOT NULL REFERENCES review_events (event_id),
    asset_id  INTEGER NOT NULL REFERENCES assets (asset_id),
    PRIMARY KEY (event_id, asset_id)
) STRICT, WITHOUT ROWID;

-- The decisions of one contribution, newest last, without a scan of every event.
CREATE INDEX review_events_by_contribution ON review_events (contribution_id, event_id);
