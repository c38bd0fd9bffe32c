"""The paper's Domain I: demonstration-biased sampling for constraint projection."""
