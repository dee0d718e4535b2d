"""Run configuration: dataset, patches, training and evaluation sections of one pipeline run."""
from __future__ import annotations

import copy
import functools
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, GetJsonSchemaHandler, create_model, field_validator, model_validator
from pydantic.json_schema import JsonSchemaValue

from schemas.base import StrictModel
from schemas.features import COLOR_FEATURES, FEATURE_SETS
from schemas.oidn import TRAINABLE_NETWORKS, oidn_network_of
from schemas.render import RenderSettings
from schemas.spec import BuiltinScene, PerturbationSpace

Split = Literal["train", "validation", "test"]
#: The splits, in the order a space's items are numbered: ``train`` items make patches,
#: ``validation`` items drive early stopping, the best checkpoint and model-size selection,
#: ``test`` items are only ever reported on.
SPLITS: tuple[Split, ...] = ("train", "validation", "test")
#: What training reads (its items, and the validation items that select checkpoints) and what an
#: evaluation reads (the validation items that choose among models, the test items it reports).
TRAINING_SPLITS: tuple[Split, ...] = ("train", "validation")
EVALUATION_SPLITS: tuple[Split, ...] = ("validation", "test")
#: Most items one space may contribute per split (a dataset item is minutes of rendering).
MAX_ITEMS = 10_000


class SpaceItems(StrictModel):
    """One perturbation space of a dataset and how many items of each split it contributes."""

    space: (Annotated[BuiltinScene, Field(title="built-in scene")]
            | Annotated[str, Field(title="space file", min_length=1)]
            | Annotated[PerturbationSpace, Field(title="inline space")]) = Field(
        title="Space: a built-in scene's (configs/perturbations/SCENE.yaml), a space file (relative: to the config "
              "file) or inline")
    # titles, not descriptions, say what each count is for: one line each in a form
    train_count: int = Field(6, ge=0, le=MAX_ITEMS, title="Train items (patches come from these)")
    validation_count: int = Field(1, ge=0, le=MAX_ITEMS,
                                  title="Validation items (early stopping, best checkpoint, model selection)")
    test_count: int = Field(2, ge=0, le=MAX_ITEMS, title="Test items (reported on, never selected on)")

    @model_validator(mode="after")
    def _some(self) -> SpaceItems:
        if self.total == 0:
            raise ValueError("a space must contribute at least one item (train_count, validation_count, test_count)")
        return self

    @property
    def total(self) -> int:
        return self.train_count + self.validation_count + self.test_count

    def count(self, split: Split) -> int:
        return getattr(self, f"{split}_count")


#: The keys of the one-space shorthand of a dataset (``SpaceItems``' fields).
ONE_SPACE = ("space", *(f"{s}_count" for s in SPLITS))


class DatasetConfig(StrictModel):
    """The items of every space in ``spaces``, numbered space by space in list order and, within a
    space, train items first, then validation, then test. Appending a space keeps every existing
    item's index (a finished dataset then renders only the new items). ``space`` plus the counts
    is shorthand for a one-space list."""

    spaces: list[SpaceItems] = Field(min_length=1, max_length=256, title="Spaces: several scenes, a space and its "
                                     "counts each (one scene: the fields above)")
    render: RenderSettings = Field(RenderSettings(), description="resolution and samples of every item")

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, data: Any) -> Any:
        if isinstance(data, dict) and "space" in data:
            if "spaces" in data:
                raise ValueError("give either space (one scene, with its counts) or spaces (a list), not both")
            data = dict(data)
            data["spaces"] = [{k: data.pop(k) for k in ONE_SPACE if k in data}]
        return data

    @classmethod
    def __get_pydantic_json_schema__(cls, core_schema: Any, handler: GetJsonSchemaHandler) -> JsonSchemaValue:
        """The JSON Schema (so the forms) offers the one-space shorthand first, ``space`` and its
        counts, then ``render``, then ``spaces`` for several; which one is given is checked by the
        model (``mcdp server`` and the flow run it)."""
        schema = handler(core_schema)
        own = handler.resolve_ref_schema(schema)
        one = handler.resolve_ref_schema(handler(SpaceItems.__pydantic_core_schema__))["properties"]
        own["properties"] = {**{k: one[k] for k in ONE_SPACE}, "render": own["properties"]["render"],
                             "spaces": own["properties"]["spaces"]}
        own.pop("required", None)
        return schema

    def count(self, split: Split) -> int:
        """Items of ``split`` over every space."""
        return sum(entry.count(split) for entry in self.spaces)


class PatchConfig(StrictModel):
    """Per item and total spp: ``per_item`` patches, a ``uniform_fraction`` of them placed uniformly
    at random and the rest by dart throwing on an importance map (colour noise, feature noise
    and edges), each then augmented (colour/normal permutation, mirroring, optional rotation)."""

    size: int = Field(32, ge=8, le=512, description="patch side in pixels")
    per_item: int = Field(32, ge=1, le=4096, description="patches per training item and ladder rung")
    seed: int = Field(0, ge=0)
    uniform_fraction: float = Field(0.25, ge=0, le=1,
                                    description="share of patches placed uniformly (1: no importance sampling)")
    spacing: float = Field(0.5, ge=0, le=2, description="minimum distance between importance-sampled patch "
                                                       "origins of one image, in patch sides (relaxed when crowded)")
    rotate: bool = Field(False, description="also rotate patches by random multiples of 90 degrees")


#: 'l1_msssim' is OIDN's training loss: 0.16 L1 + 0.84 (1 - MS-SSIM) on the transferred image
#: (``pipeline.train.loss``); the others are on linear HDR values.
Loss = Literal["mse", "relmse", "l1", "mape", "ssim", "msssim", "l1_msssim"]
#: Odd kernel sizes (an enum, so a form and the server-side JSON Schema refuse an even one).
KernelSize = Literal[3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31, 33, 35, 37, 39, 41]
#: Network inputs (``schemas.features.FEATURE_SETS``): 'full', every pipeline buffer with its
#: variance; 'albedo_normal', colour, albedo and normal only (what every renderer writes).
FeatureSet = Literal[tuple(FEATURE_SETS)]
#: Colour encodings of the network input (``schemas.features.COLOR_FEATURES``).
ColorFeatures = Literal[tuple(COLOR_FEATURES)]
#: OIDN's HDR colour networks (``schemas.oidn.TRAINABLE_NETWORKS``), the second model family beside KPCN.
OidnNetworkName = Literal[tuple(TRAINABLE_NETWORKS)]


class _Architecture:
    """Marks a ``TrainingConfig`` field that defines the network (its weights' shapes and
    meaning): ``Annotated[type, ARCH]``; ``ARCHITECTURE_FIELDS`` is derived from the marks."""

    def __repr__(self) -> str:
        return "ARCH"


ARCH = _Architecture()


class TrainingConfig(StrictModel):
    """One configurable denoiser family and how to train it."""

    steps: int = Field(400, ge=1, le=10**7, description="pre-training steps")
    learning_rate: float = Field(1e-3, gt=0, le=1, description="Adam's step size (above 1 it diverges)")
    batch_size: int = Field(16, ge=1, le=4096)
    init_from: str | None = Field(None, description="checkpoint to fine-tune (e.g. models/library-full.pt): its "
                                                    "weights and statistics are the start, its architecture the "
                                                    "network's; relative to the config file; or oidn:NETWORK "
                                                    "(e.g. oidn:rt_hdr_alb_nrm): OIDN's network with its shipped "
                                                    "weights")
    oidn_network: Annotated[OidnNetworkName | None, ARCH] = Field(
        None, description="OIDN's U-Net and input set (set by init_from: oidn:NETWORK); None: the KPCN family")
    feature_set: Annotated[FeatureSet, ARCH] = Field(
        "full", description="inputs: every buffer with variances ('full'), or colour + albedo + normal "
                            "('albedo_normal')")
    validate_every: int = Field(0, ge=0, description="steps between validations (0: only at the end)")
    early_stopping_patience: int | None = Field(
        None, ge=1, description="stop after this many validations without a new best relMSE")
    time_budget_s: float | None = Field(None, gt=0, description="stop after this many seconds")
    device: Literal["auto", "cpu", "cuda"] = "auto"
    seed: int = Field(0, ge=0)
    color_features: Annotated[ColorFeatures, ARCH] = Field(
        "log", description="colour pre-processing: log(1+c), c^(1/2.2), or [clamp(c, 0, 1), log(max(c, 1))]")
    normalization: Annotated[Literal["standardize", "zca"], ARCH] = Field(
        "standardize", description="per-feature or ZCA whitening")
    backbone: Annotated[Literal["blocks", "unet"], ARCH] = Field(
        "blocks", description="m x n block network or OIDN-style U-Net")
    block: Annotated[Literal["basic", "bottleneck"], ARCH] = Field(
        "basic", description="two 3x3 convs, or the KPCN thesis' C -> C/2 -> C/2 -> C/2 -> C block")
    residual: Annotated[bool, ARCH] = Field(True, description="blocks add their input to their output")
    blocks: Annotated[int, ARCH] = Field(2, ge=1, le=32, description="unique blocks per multi-block (n)")
    repeats: Annotated[int, ARCH] = Field(
        1, ge=1, le=16, description="passes through the multi-block, sharing weights (m)")
    channels: Annotated[int, ARCH] = Field(
        32, ge=4, le=512, description="features per pixel (U-Net: of its first level)")
    reconstruction: Annotated[Literal["kernel", "direct"], ARCH] = "kernel"
    kernel_size: Annotated[KernelSize, ARCH] = 5
    kernel_norm: Annotated[Literal["softmax", "l2", "sum"], ARCH] = "softmax"
    factorize: Annotated[bool, ARCH] = Field(False, description="denoise albedo and irradiance separately, multiply")
    albedo_kernel_size: Annotated[KernelSize, ARCH] = Field(5, description="kernel size for the albedo factor")
    scales: Annotated[int, ARCH] = Field(1, ge=1, le=4, description="image scales, each halving the resolution")
    multiscale: Annotated[Literal["sequential", "parallel"], ARCH] = "sequential"
    loss: Loss = "mape"
    finetune_loss: Loss | None = Field(None, description="loss of a fine-tuning phase after pre-training")
    finetune_steps: int = Field(0, ge=0, le=10**7, description="steps of the fine-tuning phase (after ``steps``)")
    finetune_lr_scale: float = Field(0.1, gt=0, le=1, description="fine-tuning learning rate / learning_rate")
    lr_schedule: Literal["cosine", "step"] = Field(
        "cosine", description="per phase: cosine to 0 over its progress, or x lr_decay every lr_decay_steps")
    lr_decay: float = Field(0.5, gt=0, le=1)
    lr_decay_steps: int = Field(200, ge=1)
    ema_decay: float | None = Field(None, gt=0, lt=1, description="validate, keep and ship the exponential "
                                                                 "moving average of the weights (0.99: about "
                                                                 "the last 100 steps); None: the weights as "
                                                                 "trained")
    checkpoint_every: int = Field(100, ge=0, description="steps between resumable checkpoints (0: only at the end)")
    augment: bool = Field(True, description="augment every patch again as it is loaded (colour and normal "
                                            "permutation, mirroring, quarter turns)")
    loader_workers: int = Field(0, ge=0, le=64, description="DataLoader worker processes reading and augmenting "
                                                            "patches (0: in the training process)")
    mixed_precision: bool = Field(True, description="bfloat16 autocast on CUDA (ignored on the CPU)")

    @model_validator(mode="after")
    def _consistent(self) -> TrainingConfig:
        if self.block == "bottleneck" and self.channels % 2:
            raise ValueError(f"the bottleneck block halves channels; channels must be even (got {self.channels})")
        if (self.finetune_loss is None) != (self.finetune_steps == 0):
            raise ValueError("set finetune_loss and finetune_steps > 0 together (or neither)")
        named = oidn_network_of(self.init_from)
        if named is not None and self.oidn_network not in (None, named):
            raise ValueError(f"init_from {self.init_from} starts OIDN's network {named}, oidn_network says "
                             f"{self.oidn_network}; remove oidn_network")
        return self

    @field_validator("init_from")
    @classmethod
    def _known_network(cls, value: str | None) -> str | None:
        oidn_network_of(value)
        return value

    @property
    def total_steps(self) -> int:
        """Pre-training plus fine-tuning steps."""
        return self.steps + self.finetune_steps

    @classmethod
    def __get_pydantic_json_schema__(cls, core_schema: Any, handler: GetJsonSchemaHandler) -> JsonSchemaValue:
        """The architecture fields carry no default in the JSON Schema: a form (the Prefect UI
        fills every default it is given into the values it sends) then leaves them unset, so a
        fine-tuned network keeps its checkpoint's; the default is in the description."""
        schema = handler(core_schema)
        for name in ARCHITECTURE_FIELDS:
            prop = handler.resolve_ref_schema(schema)["properties"][name]
            default = prop.pop("default")
            prop["description"] = (f"{prop['description']}; " if "description" in prop else "") + \
                f"unset: the checkpoint's when fine-tuning, else {default!r}"
            if prop.get("type") == "boolean":  # a choice, not a checkbox: a form sends an unticked box as false
                del prop["type"]
                prop["enum"] = [True, False]
        return schema


#: Fields that define a network (marked ``ARCH``): a fine-tuned model takes them from the
#: checkpoint it starts from.
ARCHITECTURE_FIELDS: tuple[str, ...] = tuple(name for name, f in TrainingConfig.model_fields.items()
                                             if ARCH in f.metadata)


class ModelSpec(StrictModel):
    """A trained checkpoint to evaluate, under its method name."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    path: str


class FlipConfig(StrictModel):
    """HDR-FLIP with a fixed exposure range (stops), so scores compare across images and nights."""

    start_exposure: float = -1.0
    stop_exposure: float = 3.5
    exposures: int = Field(5, ge=2)
    ppd: float = Field(67.0, gt=0, description="pixels per degree of visual angle")

    @model_validator(mode="after")
    def _ordered(self) -> FlipConfig:
        if self.start_exposure > self.stop_exposure:
            raise ValueError(f"start_exposure ({self.start_exposure}) must be <= stop_exposure ({self.stop_exposure})")
        return self


class StabilityConfig(StrictModel):
    """The stress suite: the first test item, corrupted with seeded faults, plus (``held_out``)
    the first item of the evaluation's first held-out space, every method judged on each
    (``schemas.report.StabilityRow``)."""

    enabled: bool = True
    spp: int = Field(8, ge=2, description="total spp of the corrupted inputs (nearest available is used)")
    seed: int = Field(0, ge=0)
    held_out: bool = Field(True, description="add the held-out scene's first item as a case")


class ModelSweepConfig(StrictModel):
    """Models of every (blocks, channels, kernel size) in the grid, trained on the run's patches with
    the run's training settings but ``steps``; per scene (and over all scenes) the smallest
    (FLOPs) within ``tolerance`` of the best validation relMSE is chosen, on validation items."""

    enabled: bool = False
    blocks: list[int] = Field([1, 2], min_length=1)
    channels: list[int] = Field([8, 16], min_length=1)
    kernel_sizes: list[int] = Field([3, 5], min_length=1)
    steps: int = Field(100, ge=1)
    tolerance: float = Field(0.02, ge=0)


class EvaluationConfig(StrictModel):
    """Every selected method on the store's test items (and on held-out items), scored against
    their references; the stability suite; the model-size sweep (selected on validation items)."""

    strip_spp: int | None = Field(None, description="total spp shown in image strips (default: every spp)")
    timing_size: int | None = Field(256, ge=16, le=4096,
                                    description="side in pixels of the input every method is timed on (the first "
                                                "test item tiled); None: the items' own size")
    timing_repeats: int = Field(5, ge=5, description="timed runs per method after one untimed warm-up (median and "
                                                     "interquartile range reported; at least 5)")
    methods: list[str] = Field(["*", "!nfor"], min_length=1,
                               description="glob patterns of method names (models included), in order; '!' "
                                           "excludes; default: all but NFOR (seconds per 64x64 image on a CPU)")
    models: list[ModelSpec] = Field(default_factory=list,
                                    description="checkpoints to evaluate; default: the run's model as 'kpcn' (a "
                                                "fine-tuned OIDN network: 'oidn-tuned')")
    device: Literal["auto", "cpu", "cuda"] = Field("cpu", description="where models run (and are timed)")
    threads: int | None = Field(1, ge=1, description="torch and OIDN CPU threads while evaluating (None: "
                                                   "unchanged); 1 is as fast at evaluation sizes and immune "
                                                   "to a loaded, shared CPU")
    trim: float = Field(0.001, ge=0, lt=0.5, description="fraction of per-pixel errors dropped at each end")
    flip: FlipConfig = FlipConfig()
    crop_size: int = Field(32, ge=8, description="side of the image crops in the report")
    held_out_spaces: list[str] | None = Field(
        None, description="perturbation spaces (YAML/JSON; relative to the config file) of scenes never trained "
                          "on, evaluated beside the test items and used by the stability suite; None: "
                          "configs/perturbations/reading_room.yaml when shipped, else another built-in scene than "
                          "the dataset's; []: none")
    held_out_count: int = Field(1, ge=1, le=64, description="items rendered per held-out space")
    stability: StabilityConfig = StabilityConfig()
    model_sweep: ModelSweepConfig = ModelSweepConfig()


class RunView(StrictModel):
    """Base of ``RunConfig`` and of its views. A view is a run config narrowed to the sections one
    flow uses (that flow's ``config`` parameter, so its deployment's form shows only those); a
    ``RunConfig`` or a wider view validates into it (attributes are read, the other sections
    dropped)."""

    model_config = ConfigDict(from_attributes=True)

    @classmethod
    def __get_pydantic_json_schema__(cls, core_schema: Any, handler: GetJsonSchemaHandler) -> JsonSchemaValue:
        """No section carries its whole default object in the JSON Schema (a form would send it
        as set values); its fields' own defaults stay."""
        schema = handler(core_schema)
        for prop in handler.resolve_ref_schema(schema)["properties"].values():
            if isinstance(prop.get("default"), dict):
                del prop["default"]
        return schema


class RunConfig(RunView):
    """One pipeline run; fields in the order a person fills a form: what to render, how to
    train, how to evaluate, then the rest."""

    name: str = Field("run", pattern=r"^[A-Za-z0-9_-][A-Za-z0-9_.-]*$", max_length=100,
                      title="Name: a directory under work_dir (letters, digits, _ . -, not starting with a dot)")
    dataset: DatasetConfig = Field(description="what to render: scenes, items per split, render settings")
    training: TrainingConfig = Field(TrainingConfig(), description="the denoiser and how to train it")
    evaluation: EvaluationConfig = Field(EvaluationConfig(), description="methods, metrics and the report")
    patches: PatchConfig = Field(PatchConfig(), description="training patches cut from the training items")
    work_dir: str = Field("runs", title="Work dir: outputs go to WORK_DIR/NAME/")
    kind: Literal["run_config"] = "run_config"


#: The sections of a run config (what a view picks from).
SECTIONS = ("dataset", "training", "evaluation", "patches")


@functools.cache
def run_view(*sections: str) -> type[RunView]:
    """The view of ``RunConfig`` holding ``sections`` (in that order), then ``name`` and
    ``work_dir``: the sections first, so a form starts with what the run does."""
    unknown = set(sections) - set(SECTIONS)
    if unknown:
        raise ValueError(f"not sections of a run config: {sorted(unknown)}")
    fields = {f: (RunConfig.model_fields[f].annotation, copy.copy(RunConfig.model_fields[f]))
              for f in (*sections, "name", "work_dir")}
    title = "".join(s.title() for s in sections) + "Run" if sections else "RunLocation"
    return create_model(title, __base__=RunView, **fields)


def validate_view(doc: dict[str, Any]) -> RunView:
    """``doc`` (a flow's ``config`` parameter, as JSON) validated as the view of the sections it
    holds (a whole run config's ``kind`` aside): every check of those sections' models,
    cross-field ones included. pydantic's ValidationError otherwise."""
    if doc.get("kind") == RunConfig.model_fields["kind"].default:
        doc = {k: v for k, v in doc.items() if k != "kind"}
    return run_view(*[s for s in SECTIONS if s in doc]).model_validate(doc)


#: The ``config`` parameter of each flow that takes one (run-pipeline takes the whole RunConfig).
DatasetRun = run_view("dataset")  #: generate-dataset, render-references
PatchesRun = run_view("patches")  #: extract-patches
TrainingRun = run_view("training")  #: train
ScheduledTrainingRun = run_view("patches", "training")  #: scheduled-training
EvaluationRun = run_view("evaluation", "training")  #: evaluate (training: the base of the size sweep)
NightlyRun = run_view("dataset", "evaluation", "training")  #: nightly-evaluation
RunLocation = run_view()  #: denoise-store: the run whose model and store it defaults to
