# TrainConfig defaults (training/train.py); any key may be overridden with `acbb train --set KEY=VALUE`.
representation: raw        # raw | envelope_order
window_length: 2048
train_hop: 1024
channels: [accel_y_m_s2]
epochs: 30
batch_size: 64
lr: 0.003
weight_decay: 0.01
patience: 6
balance_classes: true
noise_std: 0.0
gain: 0.0
amplitude_input: false     # true: also feed log10(window RMS) (absolute level); for sim-to-real keep false
envelope_log: false        # envelope_order: log1p(SES / median) before the z-score
max_shift: 0
seed: 0
model: {}                  # e.g. {dropout: 0.2}; defaults: training.model.MODEL_PRESETS[representation]
