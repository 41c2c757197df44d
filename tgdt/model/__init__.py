"""TG-DT: text encoder, transformer layers and the model."""
