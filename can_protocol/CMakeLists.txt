# placeholder: filled in by the part's own work
