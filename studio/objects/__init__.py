"""Objects and their I/O: the object.yaml format and loading (``model``), safe mesh reading
(``meshio``), procedural meshes (``meshgen``), parts suggested from the shape (``suggest``) and
the annotation editor's core (``annotate``)."""
