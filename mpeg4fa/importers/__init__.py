"""Importers: models made elsewhere become MPEG-4 face models with FaceDefTables.

* :func:`~mpeg4fa.importers.candide.import_candide`: CANDIDE-3 ``.wfm`` (animation units → tables);
* :func:`~mpeg4fa.importers.xface.import_xface`: Xface FDP XML + its mesh (raised-cosine influences →
  tables);
* :func:`~mpeg4fa.importers.landmarks.import_mesh`: any mesh + a feature-point map (MediaPipe's built in),
  handed to :mod:`mpeg4fa.authoring`.
"""
