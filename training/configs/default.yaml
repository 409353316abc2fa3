# The `acbb train` keys with their defaults, the recipe measured best across the development sets (README,
# "Results"). Generated from the key table (training/keys.py) by `python scripts/readme_tables.py`; do not edit
# (tests/test_keys.py checks that it is what the table gives). Use it as `acbb train --config FILE`; any key may
# be overridden with `--set KEY=VALUE`. A key given here wins over the one a dataset recommends; `data` and `out`
# are set by --data and --out.

# representation (str; one of raw, envelope_order): model input: envelope_order, the squared envelope spectrum on a
#   shaft-order axis (0 to max_order orders in n_orders bins), z-scored; raw: the z-scored time window
representation: envelope_order

# window_revolutions (float or null; a number > 0 or null): window length in shaft revolutions, cut from each row's
#   (recording's) own speed: the envelope-order resolution is then 1 / window_revolutions orders at any speed and fs
#   (5: 0.2 orders, enough to tell BPFO, 2xBSF and BPFI apart; 2048 samples at the CWRU 1797 rpm / 12 kHz were 5.1
#   revolutions); null: window_length samples
window_revolutions: 5.0

# train_overlap (float; in [0, 1)): revolution windows: the share of a training window that the next one overlaps
#   (evaluation windows never overlap)
train_overlap: 0.5

# samples_per_revolution (int): raw input with revolution windows: each window resampled to this many samples per
#   shaft turn (computed order tracking), so a raw model is speed-invariant too
samples_per_revolution: 512

# window_length (int): window length [samples] (WDCNN's input length) when window_revolutions is null
window_length: 2048

# train_hop (int): samples between training windows when window_revolutions is null
train_hop: 1024

# channels (list of str): signal columns of the rows, one input channel each
channels: [accel_y_m_s2]

# max_order (float): envelope_order axis: the highest shaft order (32: three harmonics of BPFI, about 10.8 orders,
#   fit)
max_order: 32.0

# n_orders (int): envelope_order axis: bins from order 0 to max_order
n_orders: 512

# envelope_band ([float, float] or str or null; [lo, hi] fractions of fs with 0 < lo < hi < 0.5, null (the whole band)
#   or "kurtogram"): envelope_order: the demodulation band as fractions of fs, above the shaft and mains lines and
#   below the anti-alias roll-off (the realism profile's transfer-path modes sit in [0.125, 0.46] fs); null: the whole
#   band; kurtogram: each window's own band of largest spectral kurtosis (Antoni's fast kurtogram,
#   acbb_sim.physics.spectra.kurtogram_band)
envelope_band: [0.15, 0.45]

# amplitude_input (bool): one more input channel per signal channel: log10 of the window's RMS, the absolute level.
#   Windows are z-scored one by one otherwise, so a real sensor's unknown gain never reaches the model: for
#   sim-to-real keep false
amplitude_input: false

# envelope_log (bool): envelope_order: log1p(SES / median) before the z-score, so lines count against the window's own
#   floor (training.features.envelope_order)
envelope_log: true

# low_order_floor (float; in [0, 8)): envelope_order: the shaft orders below it read the spectrum's floor (its median)
#   in every window, in training and at test time: a measured machine's slow level wander lives there, and no fault
#   line of a ball bearing (the cage order, 0.35-0.5, is the lowest); 0.4 covers the lowest Fourier bin of a
#   five-revolution window (0.2 orders) and its interpolation; 0: none
low_order_floor: 0.0

# envelope_segments (int; in [1, 8]): envelope_order: each window's spectrum is the mean of the spectra of this many
#   equal segments of it (Welch's averaging), in training and at test time: the order resolution is one segment's, the
#   variance of the floor's bins falls by about this factor; with window_revolutions 10 and 2 segments, the
#   five-revolution resolution from twice the signal (measured 2026-12-25: five-set mean -0.017, MFPT -0.046,
#   docs/experiments.md); 1: one spectrum of the whole window
envelope_segments: 1

# envelope_whiten (str or list of str; one of none, whitened, both or a list of them (one network each, no repeats)):
#   envelope_order: cepstrum pre-whitening (spectra.prewhiten, Borghesani et al. 2013: every Fourier coefficient at
#   unit magnitude, so the transfer path's resonances and the discrete lines are gone and the impulse timing is left):
#   none, whitened, or both stacked as the channels of one network. A list: one network per entry (a view), trained
#   alike on the same windows, their class probabilities pooled (normalised geometric mean,
#   training.evaluate.pool_members; acbb train writes an ensemble folder). The default pair: the plain spectrum reads
#   the fault lines over the machine's own resonances and lines, the whitened one the impulse timing with the transfer
#   path taken out; on the development sets each alone is right where the other fails
envelope_whiten: [none, whitened]

# epochs (int; an integer >= 1): training epochs; with weight averaging every epoch runs, and the learning rate decays
#   to 0 over them (cosine, after warmup_steps)
epochs: 12

# batch_size (int; an integer >= 1): training windows per batch (a train split of fewer windows: one smaller batch)
batch_size: 64

# lr (float; a finite number > 0): AdamW peak learning rate (per step); normalisation lets a small CNN take a large
#   rate
lr: 0.003

# weight_decay (float; a finite number >= 0): AdamW weight decay
weight_decay: 0.01

# warmup_steps (int): linear warm-up steps (at most a quarter of all steps), then cosine decay to 0 over all epochs
warmup_steps: 50

# patience (int; an integer >= 1): early stopping (average_from 0): epochs without a better validation loss before
#   training stops
patience: 6

# select_on (str; one of total, class): the validation loss that picks the epoch kept under early stopping: total
#   (cross-entropy + size MSE) or class (cross-entropy alone: the size MSE, which a real machine's unknown gain makes
#   the least transferable part, then no longer chooses the classifier)
select_on: total

# balance_classes (bool): inverse-frequency class weights: healthy rows, rarer than each fault's, weigh as much as
#   each fault
balance_classes: true

# size_loss_weight (float; a finite number >= 0): weight of the size MSE beside the cross-entropy (the size is
#   standardised, so 1 balances the two)
size_loss_weight: 1.0

# noise_std (float): augmentation (training only): white noise, relative to the window's std
noise_std: 0.0

# gain (float): augmentation: a gain drawn from U(1 - gain, 1 + gain)
gain: 0.0

# max_shift (int): augmentation: a random delay of the window grid [samples]
max_shift: 0

# speed_error (float; in [0, 0.5)): augmentation: relative error of the speed each training row is cut and
#   order-tracked at, drawn from U(-e, e) (a tachometer error; measured and not kept)
speed_error: 0.0

# slow_am (float; in [0, 1.5]): augmentation: bound of the log-amplitude std of a slow random amplitude modulation of
#   each training row, drawn from U(0, bound) once per row, band-limited to half the shaft rate (a machine's level
#   wandering with its load and speed, in every class; 0: none). 0.1 since 2026-12-24: fewer false alarms
#   (docs/experiments.md)
slow_am: 0.1

# broad_am (float; in [0, 1.5]): augmentation: bound of the log-amplitude std of a broadband random amplitude
#   modulation of each training row, drawn from U(0, bound) once per row, band-limited to 12 shaft orders
#   (training.data.broad_modulation): a measured machine's envelope floor slopes down over its first dozen orders in
#   every class, a simulated one is flat; 0: none (measured 2026-12-25: 0.25 and 0.5 call one healthy window of 675
#   faulty over five seeds and none over two, but CWRU ball faults healthy, five-set mean -0.016 and -0.041:
#   docs/experiments.md)
broad_am: 0.0

# broad_am_band (str; one of measured, below_lines): broad_am's bandwidth: measured, 12 shaft orders (where the
#   measured healthy floors slope); below_lines, up to 0.25 orders short of the row's lowest fault line (BPFO, BPFI, 2
#   x BSF), so it puts no energy at any class's line (training.data.broad_am_orders)
broad_am_band: measured

# shaft_lines (float; in [0, 2]): augmentation: bound of the log-amplitude std of a shaft-synchronous random amplitude
#   modulation of each training row, drawn from U(0, bound) once per row: each shaft harmonic 1x..16x present with
#   probability 1/2 at a random weight and phase, those within 0.25 orders of a fault line left out
#   (training.data.shaft_modulation). Lines at whole shaft orders in every class, as a real machine's unbalance,
#   misalignment and looseness put into a healthy one's envelope; 0: none (measured and not kept, docs/experiments.md)
shaft_lines: 0.0

# knocks (float; in [0, 10]): augmentation: bound of the mean number per shaft revolution of impacts that belong to no
#   bearing, added to each training row (every class) at random times, drawn from U(0, bound) once per row: decaying
#   rings in the demodulation band with peaks of 2-6 times the row's std (training.data.knock_signal); a measured
#   machine's record is impulsive in every class, a simulated floor is Gaussian; 0: none (2 and 0.5 measured
#   2026-12-24: no false alarm on any set, but CWRU ball faults called healthy, five-set mean -0.04:
#   docs/experiments.md)
knocks: 0.0

# order_masks (int; an integer >= 0): augmentation of the envelope_order input (training only): spans per window set
#   to the z-scored spectrum's mean (0), each up to order_mask_width shaft orders wide at a uniform position
#   (frequency masking, SpecAugment, Park et al. 2019): no single line may carry the decision
order_masks: 0

# order_mask_width (float; a number > 0): the widest order_masks span [shaft orders]
order_mask_width: 1.0

# label_smoothing (float; in [0, 1)): cross-entropy against (1 - e) one-hot + e / 4 (label smoothing, Szegedy et al.
#   2016): no window is trained to an infinitely sure logit (measured and not kept)
label_smoothing: 0.0

# mixup (float; the Beta parameter > 0, or 0 (off)): mixup (Zhang et al. 2018), training only: each batch blended with
#   a shuffled copy of itself, x = lam x_i + (1 - lam) x_j with lam ~ Beta(mixup, mixup), the loss blended alike; 0:
#   off (measured and not kept)
mixup: 0.0

# average_from (int; 0 (early stopping) or an epoch >= 1): k >= 1: train all epochs and keep the average of the
#   weights after epochs k..epochs (the last epoch alone if epochs < k; stochastic weight averaging, Izmailov et al.
#   2018), batch-norm statistics re-estimated on the training windows, the validation split only reporting: one model
#   whose real-data accuracy no longer swings with the epoch an early stop happens to pick. 0: early stopping, the
#   epoch of the best validation loss (select_on, patience)
average_from: 3

# val_every (int; an integer >= 1): with weight averaging, where the validation split only reports: validate after
#   every val_every-th epoch and after the last one (the other epochs' history and log lines have no validation
#   figures). A skipped validation takes from torch's random stream what a validation takes, so the weights are the
#   same whatever val_every; each validation of the CWRU grid costs about a second. Early stopping (average_from 0)
#   validates every epoch
val_every: 4

# train_splits (list of str; list train, and validation at most once besides (never test)): the dataset splits trained
#   on: [train], or with weight averaging (the validation split then only reports) [train, validation]; early stopping
#   needs the validation split held out, and the test split is never trained on
train_splits: [train]

# shuffle_buffer (int): windows in the shuffle buffer; bounds memory whatever the dataset size
shuffle_buffer: 4096

# cache_mb (int): MiB of model inputs kept in memory between epochs (train and validation splits each), so the
#   envelope spectra are computed once; what does not fit is recomputed every epoch (the same values either way)
cache_mb: 1024

# num_workers (int): DataLoader worker processes; 0 keeps one process
num_workers: 0

# threads (int; an integer >= 1): torch CPU threads (and the baseline's jobs)
threads: 2

# device (str; one of auto, cpu, cuda): auto: CUDA when present, else the CPU
device: auto

# seed (int): seed of the weights, the window order, the augmentation and the baseline
seed: 0

# baseline (bool): fit the classical-feature baseline on the same split and report it beside the network
baseline: true

# model (mapping): overrides of the architecture, training.model.MODEL_PRESETS[representation] (--set
#   model.FIELD=VALUE sets one), e.g. {dropout: 0.2}. norm: group (the envelope_order preset: group norm after each
#   convolution and layer norm in the dense layer, Wu & He 2018, so each window, synthetic or real, is normalised by
#   itself) or batch (raw: WDCNN's batch norm, whose statistics are the synthetic training set's; needed by acbb
#   benchmark --adabn)
model: {}
