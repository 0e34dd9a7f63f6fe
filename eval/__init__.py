"""Many episodes: scenario suites (scenarios/), batch jobs (jobs/), scores (scoring/), reports (reports/), drawing
(rendering/), the instruction dataset (dataset/), the evaluation board (board/) and generated networks (netgen/)."""
