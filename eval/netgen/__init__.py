"""Generated training networks: seeded layouts (netgenerate or plain-XML templates through netconvert), road classes,
demand from randomTrips, ego routes, validation and a summary. `eval.netgen.generator` is the entry point."""
