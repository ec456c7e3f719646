"""Analysis of sway, for people and the model alike: the posturography measures, the reference
recordings and their ranges, the model-to-person distance, Romberg quotients, population tables,
figures and Markdown. Functions return data; only plots.py draws."""
