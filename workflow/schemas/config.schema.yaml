$schema: "https://json-schema.org/draft/2020-12/schema"
description: Configuration of the stereomatch workflow (see config/README.md for every key).
type: object
additionalProperties: false
properties:
  scenes:
    description: The scenes to run; each becomes resources/scenes/<dataset>/<scene id>.
    type: array
    minItems: 1
    items:
      type: object
      additionalProperties: false
      properties:
        dataset:
          type: string  # the enum (stereomatch.datasets.DATASETS) is filled in from the library
        scene:
          type: string
          minLength: 1
          pattern: "^[A-Za-z0-9_][A-Za-z0-9_.-]*$"
          description: "One folder inside its dataset's folder (never . or .., never hidden)."
        variant:
          description: Middlebury 2014 calibration variant (the enum is filled in from the library).
          type: string
        view:
          description: Middlebury 2014 right view, im1 (""), im1E ("E") or im1L ("L").
          type: string
        resolution:
          description: MiddEval3 size (Q, H or F).
          type: string
        size:
          description: Middlebury 2005/2006 size (FullSize, HalfSize, ThirdSize; default ThirdSize).
          type: string
        illumination:
          description: Middlebury 2005/2006 illumination of the views (1-3; default 1).
          type: integer
        exposure:
          description: Middlebury 2005/2006 exposure of the views (0-2; default 1).
          type: integer
        gt_divisor:
          description: A local folder of view1/view5 + disp1.png (or im2/im6 + disp2.png), what the GT values are divided by.
          type: number
          exclusiveMinimum: 0
        scale:
          description: Resize factor for this scene (overrides the dataset's and the global one).
          type: number
          exclusiveMinimum: 0
        ndisp:
          description: Full-size disparity range (default calib.txt's ndisp).
          type: integer
          minimum: 1
        disparity_range:
          description: Full-size search range [dmin, dmax] in px, negative values allowed (instead of ndisp).
          type: array
          items: {type: integer}
          minItems: 2
          maxItems: 2
      required: [dataset, scene]
  scale:
    description: Global resize factor of the working resolution (the paper resized its images).
    type: number
    exclusiveMinimum: 0
    default: 1.0
  scales:
    description: Resize factor per dataset, overriding scale.
    type: object
    propertyNames: {}  # the dataset names, filled in from the library
    additionalProperties:
      type: number
      exclusiveMinimum: 0
    default: {}
  # The allowed method and cost names (and the defaults, the paper's six methods and three
  # costs) are filled in from stereomatch's registry when the workflow validates a config.
  methods:
    type: array
    minItems: 1
    uniqueItems: true
    items:
      type: string
  costs:
    type: array
    minItems: 1
    uniqueItems: true
    items:
      type: string
  defaults:
    description: >-
      Option presets under options: "tuned" (the methods' defaults, chosen by stereomatch's tuning
      procedure) or "untuned" (the earlier hand-picked values; stereomatch.presets).
    type: string
    default: tuned
  options:
    description: Method options (keyword arguments of stereomatch.match), checked against the registry's specs.
    type: object
    additionalProperties: {type: object}
    default: {}
  synthetic:
    description: Size and seed of the generated scenes.
    type: object
    additionalProperties: false
    properties:
      width: {type: integer, minimum: 16, default: 240}
      height: {type: integer, minimum: 16, default: 180}
      ndisp: {type: integer, minimum: 4, default: 32}
      seed: {type: integer, minimum: 0, default: 0}
    default: {}
  download:
    description: Where and how to download the Middlebury data.
    type: object
    additionalProperties: false
    properties:
      base_urls:
        description: Mirror per dataset (default the Middlebury servers); for local, the folder of scene folders.
        type: object
        additionalProperties: {type: string}
        default: {}
      checksums:
        description: sha256 list to verify downloads against (default the package's list).
        type: [string, "null"]
        default: null
      retries: {type: integer, minimum: 0, default: 4}
      timeout:
        description: Seconds a download may go without progress (under 64 KiB received) before the attempt fails.
        type: number
        exclusiveMinimum: 0
        default: 60
    default: {}
  figures:
    type: object
    additionalProperties: false
    properties:
      grid_scenes:
        description: Scenes (<dataset>/<scene id>) that get a disparity grid per cost; empty = the first configured scene.
        type: array
        items: {type: string}
        default: []
      paper_scenes:
        description: >-
          Per cost, the scenes (<dataset>/<scene id>) of the paper-layout figure fig3/4/5 (the paper's
          Figs 3-5); a cost left out takes the first three configured scenes.
        type: object
        additionalProperties:
          type: array
          items: {type: string}
          minItems: 1
        default: {}
    default: {}
  middeval3_export:
    description: Also write results/middeval3/<scene>/disp0<ALG>.pfm and time<ALG>.txt.
    type: boolean
    default: false
  threads_per_job:
    type: integer
    minimum: 1
    default: 1
  worker:
    description: >-
      Local runs fork every job from one warm worker process (workflow/scripts/worker.py)
      instead of starting a fresh Python per job; false runs each job in its own process.
    type: boolean
    default: true
required: [scenes]
