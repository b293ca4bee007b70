"""The shipped scene library, installed as the package data ``mjcbf.scenes``
(see :func:`mjcbf.scenefile.library.scene_library_dir`)."""
