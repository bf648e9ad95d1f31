/* camera, light_source, background and global_settings. */
#include "parse_internal.h"

#include <math.h>
#include <string.h>

/* angle F with the keyword current. POV-Ray refuses a negative angle and one of 180 or
 * more, and scales the direction only for an angle > 0: `angle 0` is ignored (an earlier
 * angle with it, since only the last one given counts). */
static bo_status parse_angle(parser *p, scene_camera *c) {
    TRY(scene__next(p));
    token at = p->tok;
    TRY(scene__parse_float(p, &c->angle));
    if (!(c->angle >= 0.0 && c->angle < 180.0)) {
        return scene__error_at(p, &at, BO_ERR_PARSE,
                               "camera angle must be at least 0 and less than 180 degrees, "
                               "found %g",
                               c->angle);
    }
    c->has_angle = c->angle > 0.0;
    if (!c->has_angle) {
        c->angle = 0.0; /* -0 too */
    }
    return BO_OK;
}

/* POV-Ray applies look_at once the block is read, with the final location, and refuses a
 * direction whose squared length is below its EPSILON (1e-10), i.e. a look_at closer
 * than 1e-5 to the location. Reported at the look_at that counts (the last one). */
static bo_status check_look_at(parser *p, const scene_camera *c, const token *at) {
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) {
        double d = c->look_at[k] - c->location[k];
        d2 += d * d;
    }
    if (d2 < PARSE_EPS) {
        return scene__error_at(p, at, BO_ERR_PARSE,
                               "camera: look_at must be at least 1e-5 away from the location "
                               "(POV-Ray: \"Camera location and look_at point must be "
                               "different.\"), found a distance of %g",
                               sqrt(d2));
    }
    return BO_OK;
}

bo_status scene__parse_camera(parser *p) {
    token kw = p->tok;
    if (p->sc->has_camera) {
        return scene__error_at(p, &kw, BO_ERR_PARSE,
                               "a second camera (the first is at %u:%u): POV-Ray would modify "
                               "the first one in place; write one camera",
                               p->camera_line, p->camera_col);
    }
    TRY(scene__next(p));
    TRY(scene__open_block(p, &kw));
    scene_camera *c = &p->sc->camera;
    scene_camera_defaults(c);
    token look_at_tok = kw;
    for (;;) {
        token item = p->tok;
        double *vec = NULL;
        if (item.kind == TOK_KEYWORD) {
            switch ((kw_id)item.id) {
                case KW_PERSPECTIVE: TRY(scene__next(p)); continue;
                case KW_LOCATION: vec = c->location; break;
                case KW_DIRECTION: vec = c->direction; break;
                case KW_UP: vec = c->up; break;
                case KW_RIGHT: vec = c->right; break;
                case KW_SKY: vec = c->sky; break;
                case KW_LOOK_AT:
                    vec = c->look_at;
                    c->has_look_at = true;
                    look_at_tok = item;
                    break;
                case KW_ANGLE: TRY(parse_angle(p, c)); continue;
                default: break;
            }
        }
        if (vec) {
            TRY(scene__next(p));
            TRY(scene__parse_vector3(p, vec));
            continue;
        }
        mat4 t;
        bool found;
        TRY(scene__parse_transform(p, &t, &found));
        if (!found) {
            break;
        }
        c->transform = mat4_mul(&c->transform, &t);
    }
    TRY(scene__close_block(p, &kw));
    if (c->has_look_at) {
        TRY(check_look_at(p, c, &look_at_tok));
    }
    scene_camera_view view;
    bo_error e;
    bo_error_clear(&e);
    if (scene_camera_resolve(c, &view, &e) != BO_OK) {
        return scene__error_at(p, &kw, BO_ERR_PARSE, "%s", e.message);
    }
    if (view.sky_parallel) {
        scene__warn_at(p, look_at_tok.file, look_at_tok.line, look_at_tok.col,
                       "camera: sky is parallel to the viewing direction; the right vector is "
                       "kept as given");
    }
    p->sc->has_camera = true;
    p->camera_line = kw.line;
    p->camera_col = kw.col;
    return BO_OK;
}

bo_status scene__parse_light(parser *p) {
    token kw = p->tok;
    TRY(scene__next(p));
    TRY(scene__open_block(p, &kw));
    scene_light l;
    memset(&l, 0, sizeof l); /* no colour given: black, as in POV-Ray */
    TRY(scene__parse_vector3(p, l.position));
    bool comma;
    TRY(scene__accept(p, TOK_COMMA, &comma));
    for (;;) {
        if (scene__starts_colour(p)) {
            TRY(scene__parse_colour(p, l.colour));
            continue;
        }
        if (scene__is_kw(p, KW_SHADOWLESS)) {
            l.shadowless = true;
            TRY(scene__next(p));
            continue;
        }
        if (scene__is_kw(p, KW_FADE_DISTANCE) || scene__is_kw(p, KW_FADE_POWER)) {
            double *target = scene__is_kw(p, KW_FADE_DISTANCE) ? &l.fade_distance : &l.fade_power;
            TRY(scene__next(p));
            TRY(scene__parse_float(p, target));
            continue;
        }
        mat4 t;
        bool found;
        TRY(scene__parse_transform(p, &t, &found));
        if (!found) {
            break;
        }
        mat4_apply_point(&t, l.position, l.position);
    }
    TRY(scene__close_block(p, &kw));
    return scene_add_light(p->sc, &l, p->err);
}

bo_status scene__parse_background(parser *p) {
    token kw = p->tok;
    TRY(scene__next(p));
    TRY(scene__open_block(p, &kw));
    TRY(scene__parse_colour(p, p->sc->background));
    p->sc->has_background = true;
    return scene__close_block(p, &kw);
}

bo_status scene__parse_global_settings(parser *p) {
    token kw = p->tok;
    TRY(scene__next(p));
    TRY(scene__open_block(p, &kw));
    scene *s = p->sc;
    for (;;) {
        token item = p->tok;
        if (scene__is_kw(p, KW_ASSUMED_GAMMA)) {
            double g;
            TRY(scene__next(p));
            TRY(scene__parse_float(p, &g));
            if (s->has_assumed_gamma) {
                scene__warn_at(p, item.file, item.line, item.col,
                               "assumed_gamma given twice; the second one is ignored");
            } else {
                s->assumed_gamma = g;
                s->has_assumed_gamma = true;
            }
        } else if (scene__is_kw(p, KW_AMBIENT_LIGHT)) {
            TRY(scene__next(p));
            if (scene__starts_colour(p)) {
                TRY(scene__parse_colour(p, s->ambient_light));
            } else {
                TRY(scene__parse_vector3(p, s->ambient_light));
            }
        } else {
            break;
        }
    }
    return scene__close_block(p, &kw);
}
