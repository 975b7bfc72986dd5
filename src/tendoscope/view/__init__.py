"""3D views of estimated shapes in the browser (viser; extra ``viewer``).

- :mod:`tendoscope.view.geometry`: centre line, tube and tendon paths of a model at ``q``
  (numpy only, from the model's public pose API);
- :mod:`tendoscope.view.scene`: the viser scene, :class:`~tendoscope.view.scene.LiveView`
  (``tendoscope live --view``) and :class:`~tendoscope.view.scene.RunView` (``tendoscope
  view``, a finished run with a time slider).

Why viser: a pure-Python server with its web client bundled in the wheel (no separate
viewer binary or wasm download), whose scene state lives in the Python process (so tests
can check what the browser is sent), with GUI widgets (slider, play) built in; rerun-sdk
would add a large native wheel and its own recording model for what is here one rod.
"""
