site_name: mpeg4fa
site_description: MPEG-4 facial animation — face scenes, FAP streams, FaceDefTables decoding, lip sync, export and rendering
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
nav:
  - Home: index.md
  - Command line: cli.md
  - Scenes: scene.md
  - FAP streams: fap.md
  - Decoder: decoder.md
  - Export: export.md
  - Default model: model.md
  - Gallery: gallery.md
  - Rendering: render.md
  - Validation: validate.md
  - Speech: speech.md
  - Importers: importers.md
  - Conformance: conformance.md
  - Visual prosody: prosody.md
  - Rig bridges: rigs.md
  - BIFS node types: bifs.md
  - Languages and audio: languages.md
  - Web player: web.md
  - Live talking heads: live.md
  - Batch and Dask: batch.md
  - FBA bitstream: fba.md
  - PFAP streaming: pfap.md
  - Limits and hostile input: limits.md
  - Performance: performance.md
  - Testing: testing.md
exclude_docs: |
  README.head.md
  assemble_readme.py
