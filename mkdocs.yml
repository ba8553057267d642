# The documentation site: `mkdocs serve` to read it locally, `mkdocs build --strict` as CI runs it
# (`pip install -e ".[docs]"`). Sources in docs/; the build goes to site/ (ignored by git).
site_name: liescrew
site_description: Rigid-body dynamics in the language of Lie groups and screw theory, in pure NumPy, checked against Pinocchio
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - search.suggest
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      toggle: {icon: material/weather-night, name: dark}
    - scheme: slate
      toggle: {icon: material/weather-sunny, name: light}

# Every link and anchor inside the site is checked; with strict, a broken one fails the build.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - The equation of motion: equation-of-motion.md
      - States and coordinate spaces: states.md
      - Fixed and floating bases: floating-base.md
      - Real-world URDFs, mimic joints and armature: urdf.md
      - Derivatives, regressor and identification: derivatives.md
      - Task space: taskspace.md
      - Symbolic M, C, N: symbolic.md
      - Contacts and constrained dynamics: contacts.md
      - Simulation and the rigid body: simulation.md
      - Sweeps on Dask: sweeps.md
      - The command line: cli.md
      - Errors and bad input: errors.md
      - Conventions and Pinocchio: conventions.md
      - Validation against Pinocchio: validation.md
  - Speed:
      - Backends, first use and the cache: backends.md
      - JAX (jit, vmap, grad): jax.md
      - Benchmarks: benchmarks.md
      - "Results: dynamics": results.md
      - "Results: derivatives": results-derivatives.md
      - "Results: sweeps": results-sweeps.md
  - API reference:
      - api/index.md
      - Robot: api/robot.md
      - Primitives (so3, se3, inertia): api/primitives.md
      - Simulation and the rigid body: api/simulate.md
      - Identification: api/identify.md
      - Sweeps: api/sweep.md
      - Validation and robots: api/validate.md
      - Symbolic: api/symbolic.md
      - JAX: api/jax.md
      - Backends and generated code: api/compiled.md
      - Algorithms (internal): api/algorithms.md
  - Architecture: architecture.md
