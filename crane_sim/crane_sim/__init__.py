"""crane_sim: railway crane leveling simulator (plant model, plant and recorder nodes)."""
