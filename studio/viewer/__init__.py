"""The 3D studio shell (viser): ``Studio`` serves one ``Session`` per browser. Nothing else in
``studio`` imports viser, and this shell imports only the core (never ``studio.api``): what it
shares with the API (the data store, the plan-job pool) it is given by ``studio.serving.launch``."""
