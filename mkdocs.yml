site_name: urwire
site_description: Universal Robots Ethernet interfaces for Python, with an embedded controller simulator
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  _ext/
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  font: false            # no web fonts: the site works offline
  features:
    - navigation.sections
    - content.code.copy
  palette:
    - scheme: default
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - scheme: slate
      toggle:
        icon: material/brightness-4
        name: Light mode

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Moving the robot: control.md
  - Switching from ur_rtde: compat.md
  - Interfaces:
      - RTDE: rtde.md
      - Dashboard: dashboard.md
      - Primary / secondary: primary.md
      - Real-time: realtime.md
      - PolyScope X Robot API: polyscope-x.md
      - Interpreter mode: interpreter-mode.md
  - Simulator: simulator.md
  - Physics (contact, force): physics.md
  - URScript on the simulator: urscript.md
  - PolyScope programs: programs.md
  - Testing with pytest: testing.md
  - Testing ROS 2 and URCL code: urcl.md
  - Recording: recording.md
  - Command line: cli.md
  - Benchmarks: benchmarks.md
  - Architecture: architecture.md
  - API reference:
      - urwire: api/urwire.md
      - urwire.control: api/control.md
      - urwire.rtde: api/rtde.md
      - urwire.dashboard: api/dashboard.md
      - urwire.primary: api/primary.md
      - urwire.robot_api: api/robot_api.md
      - urwire.interpreter: api/interpreter.md
      - urwire.sim: api/sim.md
      - urwire.sim.urscript: api/urscript.md
      - urwire.program: api/program.md
      - urwire.record: api/record.md
      - urwire.errors: api/errors.md

markdown_extensions:
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:
      base_path: [!relative $config_dir]
      check_paths: true
  - mkdocs-click

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - !relative $config_dir/docs/_ext/runtime_signatures.py
              - !relative $config_dir/docs/_ext/sphinx_roles.py
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            heading_level: 2
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            filters: ["!^_"]
            show_if_no_docstring: true
            inherited_members: false
