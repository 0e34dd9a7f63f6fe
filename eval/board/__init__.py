"""The evaluation board: a static web site built from run folders (`eval --out`, `run --out`) without rerunning
anything. `runs` reads the folders, `overview` makes the tables and failure counts, `replay_data` and `map_data`
turn logs and networks into the compact data the browser draws, `site` writes it all beside the static pages in
`static/`, and `serve` serves a site on the loopback interface."""
