"""davi.viewer: viser browser app over saved model and result artifacts (never imports exudyn)."""
