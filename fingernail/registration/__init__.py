"""Registering a data set with its AAM (dissertation §3.4–3.5).

- :mod:`.training` — training-image selection by force-space groups (§3.4.1);
- :mod:`.dataset` — every image in capture order, automatic initialisation, the refinement
  loop (§3.4.6);
- :mod:`.textures` — the registered pixels of every image (the textures artefact);
- :mod:`.error` — kernel registration error (§3.5, eqs 3.8–3.9) and landmark error
  against the simulator's truth.
"""
