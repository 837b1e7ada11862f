"""What a person reads: colours, figures, the HTML report, the meshcat viewer
and the headless browser that checks it."""
