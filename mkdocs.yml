# The documentation site: `make docs` (mkdocs build --strict); sources in docs/.
site_name: lmisafe
site_description: Safe robust state feedback and barrier certificates for uncertain polytopic linear systems under saturation, by LMIs, with independent verification.
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  tutorials/*.py
  figures/.certs/
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
            show_signature_annotations: true
            separate_signature: true
nav:
  - Home: index.md
  - Install: install.md
  - Walkthrough: walkthrough.md
  - Tutorials:
      - tutorials.md
      - The paper's examples: tutorials/executed/paper_examples.md
      - A plant of your own: tutorials/executed/own_plant.md
      - A study: tutorials/executed/study.md
  - Reference:
      - Command line: usage.md
      - Problem file: problem-file.md
      - Methods:
          - Overview and continuous time: methods/index.md
          - Discrete time: methods/discrete.md
          - Sampled data: methods/sampled.md
      - Certificates and verify: certificates.md
      - Sweeps and studies: studies.md
      - Pictures and simulation: simulation.md
      - "Upper bounds: lmisafe bound": bounds.md
      - MATLAB and python-control: interop.md
      - Output feedback and anti-windup: loop.md
      - Disturbances and the L2 gain: disturbances.md
  - Performance:
      - What is fast: performance.md
      - Measured tables: benchmarks.md
  - Architecture: architecture.md
  - API: api.md
