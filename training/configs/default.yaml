# TrainConfig defaults (training/train.py), the recipe measured best across the development sets (README,
# "Results"); any key may be overridden with `acbb train --set KEY=VALUE`. tests/test_training.py checks that this
# file and the dataclass agree.
representation: envelope_order   # raw | envelope_order
window_revolutions: 5.0          # windows of 5 shaft turns from each row's own speed; null: window_length samples
train_overlap: 0.5               # revolution windows: training windows overlap by half
samples_per_revolution: 512      # raw + revolution windows: order-tracked input length per turn
window_length: 2048              # samples, when window_revolutions is null
train_hop: 1024                  # samples, when window_revolutions is null
channels: [accel_y_m_s2]
max_order: 32.0
n_orders: 512
envelope_band: [0.15, 0.45]      # fractions of fs; null: the whole band; kurtogram: per window by spectral kurtosis
envelope_log: true               # envelope_order: log1p(SES / median) before the z-score
envelope_whiten: [none, whitened]  # one network per view (none | whitened | both), probabilities pooled
amplitude_input: false           # true: also feed log10(window RMS) (absolute level); for sim-to-real keep false
epochs: 12
batch_size: 64
lr: 0.003
weight_decay: 0.01
patience: 6
select_on: total                 # the validation loss that picks the epoch kept: total (cross-entropy + size MSE) | class
balance_classes: true            # inverse-frequency class weights (healthy weighs as much as each fault)
noise_std: 0.0
gain: 0.0
max_shift: 0
speed_error: 0.0                 # augmentation: each row order-tracked at its speed x U(1 - e, 1 + e)
order_masks: 0                   # envelope_order input: spans per window set to 0 while training
order_mask_width: 1.0            # the widest span [shaft orders]
label_smoothing: 0.0             # cross-entropy against (1 - e) one-hot + e / 4 (measured and not kept)
mixup: 0.0                       # Beta parameter of mixup's blend weights; 0: off (measured and not kept)
average_from: 3                  # train all epochs, keep the weight average of epochs 3.. (SWA); 0: early stopping
train_splits: [train]            # the splits trained on; with average_from >= 1 also [train, validation]
seed: 0
model: {}                        # e.g. {dropout: 0.2}; defaults: training.model.MODEL_PRESETS[representation]
