"""The bundled reference data sets (``*.toml``) and studies (``studies/*.toml``), installed as the package
``pipelines.data`` (``pyproject.toml``: ``package-dir``) and read with :mod:`importlib.resources`;
``aeromodal studies`` lists them and copies one out (:mod:`pipelines.catalog`)."""
