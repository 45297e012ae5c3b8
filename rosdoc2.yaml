## The documentation build under rosdoc2 (``rosdoc2 build --package-path .``).
type: 'rosdoc2 config'
version: 1

---

settings: {
    ## doc/conf.py generates the Python API page from the public names; sphinx-apidoc's
    ## module pages would document each name twice.
    never_run_sphinx_apidoc: true,
    always_run_doxygen: false,
    ## rosdoc2 0.2 (PyPI) has no never_run_sphinx_apidoc and runs it for every ament_python
    ## package: documented as ament_cmake (no C++ here, so no doxygen either), it does not.
    override_build_type: 'ament_cmake',
}
builders:
    - sphinx: {
        name: 'rdsr_model',
        output_dir: '',
        sphinx_sourcedir: 'doc',
      }
