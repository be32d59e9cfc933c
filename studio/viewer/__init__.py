"""The 3D studio shell (viser): ``Studio`` serves one ``Session`` per browser. Nothing else in
``studio`` imports viser."""
